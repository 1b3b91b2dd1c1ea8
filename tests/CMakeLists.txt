include(GoogleTest)

# Real data lives beside the checkout (AEROASIS_SHARED_DATA_DIR, ../shared/data); tests that need
# it skip when it is absent.

function(aeroasis_test_suite module)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(aeroasis_${module}_tests ${sources})
  target_include_directories(aeroasis_${module}_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(aeroasis_${module}_tests PRIVATE ${ARGN} GTest::gtest GTest::gtest_main
                        aeroasis_warnings)
  target_compile_definitions(aeroasis_${module}_tests PRIVATE
    AEROASIS_SHARED_DATA_DIR="${AEROASIS_SHARED_DATA_DIR}"
    AEROASIS_CLI_PATH="$<TARGET_FILE:aeroasis_cli>")
  # The README check reads the module's README from the source tree.
  set(readme_test ${CMAKE_CURRENT_SOURCE_DIR}/${module}/tunables_readme_test.cpp)
  if(EXISTS ${readme_test})
    set_source_files_properties(${readme_test}
      PROPERTIES COMPILE_DEFINITIONS AEROASIS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
  gtest_discover_tests(aeroasis_${module}_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS ${module})
endfunction()

aeroasis_test_suite(core aeroasis::core)
# exiv2: the intrinsics tests write EXIF focal-length tags into their test images.
aeroasis_test_suite(vehicle aeroasis::vehicle ${OpenCV_LIBS} exiv2lib)
aeroasis_test_suite(sim aeroasis::sim ${OpenCV_LIBS})
# The renderer's lane kernels are tested against its scalar code (sim/src/render_lanes.hpp).
target_include_directories(aeroasis_sim_tests PRIVATE ${PROJECT_SOURCE_DIR}/sim/src)
# The executive, the planner, perception and analysis are tested in flights of the simulator; the
# planner's closed loop takes its options from the scenario as the mission does (mission/).
aeroasis_test_suite(exec aeroasis::exec aeroasis::sim)
aeroasis_test_suite(planning aeroasis::planning aeroasis::sim aeroasis::mission)
# GDAL: the GeoTIFF tests read the files back.
aeroasis_test_suite(perception aeroasis::perception aeroasis::sim ${OpenCV_LIBS} GDAL::GDAL)
# The descriptor-matching kernels are internal to the perception library; their test checks that
# every kernel the CPU runs agrees with the portable one.
target_include_directories(aeroasis_perception_tests PRIVATE ${PROJECT_SOURCE_DIR}/perception/src)
aeroasis_test_suite(analysis aeroasis::analysis aeroasis::sim aeroasis::mission ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
# The chord bound of the pairwise distance tests is internal to the analysis library.
target_include_directories(aeroasis_analysis_tests PRIVATE ${PROJECT_SOURCE_DIR}/analysis/src)
aeroasis_test_suite(data aeroasis::data SQLite::SQLite3 nlohmann_json::nlohmann_json)
aeroasis_test_suite(uplink aeroasis::uplink)
aeroasis_test_suite(mission aeroasis::mission)
# The science worker is internal to the mission library; its test drives it directly.
target_include_directories(aeroasis_mission_tests PRIVATE ${PROJECT_SOURCE_DIR}/mission/src)
aeroasis_test_suite(replay aeroasis::replay)
aeroasis_test_suite(report aeroasis::report aeroasis::vehicle ${OpenCV_LIBS})
aeroasis_test_suite(apps aeroasis::vehicle aeroasis::sim aeroasis::mission aeroasis::data aeroasis::report GDAL::GDAL)
if(TARGET aeroasis_apps_tests)
  add_dependencies(aeroasis_apps_tests aeroasis_cli)
endif()
aeroasis_test_suite(campaign aeroasis::campaign nlohmann_json::nlohmann_json)
# A real single-node Slurm on this machine runs a campaign through `--engine slurm` and must give
# the local engine's campaign.json byte for byte (about a minute on 2 cores). It needs root,
# slurm-wlm and munge (scripts/deps.sh) and fails, never skips, without them.
add_test(NAME CampaignSlurm.EngineMatchesTheLocalEngineByteForByte
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/campaign/slurm_cluster_test.sh
                 $<TARGET_FILE:aeroasis_cli> ${CMAKE_CURRENT_SOURCE_DIR}/campaign/short_campaign.yaml)
set_tests_properties(CampaignSlurm.EngineMatchesTheLocalEngineByteForByte
                     PROPERTIES LABELS "campaign;slurm" TIMEOUT 600)
