aeroasis_module(core
  PUBLIC_DEPS Eigen3::Eigen tl::expected nlohmann_json::nlohmann_json
  PRIVATE_DEPS yaml-cpp ${GeographicLib_LIBRARIES} fmt::fmt)
target_include_directories(aeroasis_core PRIVATE ${GeographicLib_INCLUDE_DIRS})

# The embedded scenarios: each scenarios/<name>.yaml becomes a string in the library, so
# `aeroasis sim --scenario field-demo` works from any directory.
file(GLOB scenario_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/*.yaml)
set(embedded_cpp ${CMAKE_CURRENT_BINARY_DIR}/embedded_scenarios.cpp)
add_custom_command(
  OUTPUT ${embedded_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${embedded_cpp} -DINPUTS="${scenario_files}"
          -DFUNCTION=EmbeddedScenarioTexts
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenarios.cmake
  DEPENDS ${scenario_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenarios.cmake
  COMMENT "Embedding scenarios")
target_sources(aeroasis_core PRIVATE ${embedded_cpp})
