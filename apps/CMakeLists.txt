# The `aeroasis` command: the one place where modules are wired together.
file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The report writer (report.html of replay and fly) is a small library of its own: tests link it.
list(REMOVE_ITEM app_sources ${CMAKE_CURRENT_SOURCE_DIR}/html_report.cpp)
add_library(aeroasis_html_report STATIC html_report.cpp)
target_include_directories(aeroasis_html_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(aeroasis_html_report PUBLIC aeroasis::core PRIVATE ${OpenCV_LIBS} fmt::fmt aeroasis_warnings)
add_executable(aeroasis_cli ${app_sources})
set_target_properties(aeroasis_cli PROPERTIES OUTPUT_NAME aeroasis
                                              RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(aeroasis_cli PRIVATE aeroasis::core aeroasis::vehicle aeroasis::exec aeroasis::planning aeroasis::perception aeroasis::data aeroasis::analysis aeroasis::uplink aeroasis::campaign
                      CLI11::CLI11 spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json Threads::Threads
                      aeroasis_warnings)
target_link_libraries(aeroasis_cli PRIVATE aeroasis_html_report)
