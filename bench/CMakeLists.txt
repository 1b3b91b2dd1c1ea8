# Benchmarks print figures (medians, ratios measured side by side); they are never timed tests.
function(aeroasis_bench name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} aeroasis_warnings)
  target_compile_definitions(${name} PRIVATE
    AEROASIS_SHARED_DATA_DIR="${AEROASIS_SHARED_DATA_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endfunction()

file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  if(name MATCHES "^planning_")
    aeroasis_bench(${name} aeroasis::planning fmt::fmt)
  elseif(name MATCHES "^data_")
    aeroasis_bench(${name} aeroasis::data fmt::fmt)
  elseif(name MATCHES "^analysis_")
    aeroasis_bench(${name} aeroasis::analysis fmt::fmt)
  elseif(name MATCHES "^perception_")
    # The replay pipeline `aeroasis replay` runs (replay/replay.hpp), and its CLI for the whole
    # replay as shipped.
    aeroasis_bench(${name} aeroasis::replay aeroasis::perception ${OpenCV_LIBS} fmt::fmt
                   spdlog::spdlog nlohmann_json::nlohmann_json)
    target_compile_definitions(${name} PRIVATE AEROASIS_CLI_PATH="$<TARGET_FILE:aeroasis_cli>")
    add_dependencies(${name} aeroasis_cli)
  elseif(name MATCHES "^sim_")
    # Flies the built CLI itself (the shipped wiring of the mission loop), as a child process.
    aeroasis_bench(${name} aeroasis::core fmt::fmt nlohmann_json::nlohmann_json)
    target_compile_definitions(${name} PRIVATE AEROASIS_CLI_PATH="$<TARGET_FILE:aeroasis_cli>")
    add_dependencies(${name} aeroasis_cli)
  endif()
endforeach()
# The crash stress run shares the SIGKILL test's harness (tests/data/store_crash_harness.hpp).
target_include_directories(data_crash_stress PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# Trains and scores signatures on views the simulator renders of its generated terrains.
target_link_libraries(analysis_terrain_signatures PRIVATE aeroasis::sim aeroasis::mission)

# Renders the simulated cameras' frames in-process, on the simulator's own renderer.
target_link_libraries(sim_render PRIVATE aeroasis::sim aeroasis::mission)
