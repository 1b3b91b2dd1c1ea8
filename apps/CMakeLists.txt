# The `aeroasis` command: the one place where modules are wired together.
file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(aeroasis_cli ${app_sources})
set_target_properties(aeroasis_cli PROPERTIES OUTPUT_NAME aeroasis
                                              RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(aeroasis_cli PRIVATE aeroasis::core aeroasis::vehicle aeroasis::sim aeroasis::exec aeroasis::planning aeroasis::perception aeroasis::data aeroasis::analysis aeroasis::uplink aeroasis::report aeroasis::mission aeroasis::replay aeroasis::campaign
                      CLI11::CLI11 spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json Threads::Threads
                      aeroasis_warnings)

