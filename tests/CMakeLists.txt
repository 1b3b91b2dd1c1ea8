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
  gtest_discover_tests(aeroasis_${module}_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS ${module})
endfunction()

aeroasis_test_suite(core aeroasis::core)
# exiv2: the intrinsics tests write EXIF focal-length tags into their test images.
aeroasis_test_suite(vehicle aeroasis::vehicle ${OpenCV_LIBS} exiv2lib)
aeroasis_test_suite(exec aeroasis::exec)
aeroasis_test_suite(planning aeroasis::planning)
# GDAL: the GeoTIFF tests read the files back.
aeroasis_test_suite(perception aeroasis::perception ${OpenCV_LIBS} GDAL::GDAL)
# The descriptor-matching kernels are internal to the perception library; their test checks that
# every kernel the CPU runs agrees with the portable one.
target_include_directories(aeroasis_perception_tests PRIVATE ${PROJECT_SOURCE_DIR}/perception/src)
aeroasis_test_suite(analysis aeroasis::analysis ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
# The chord bound of the pairwise distance tests is internal to the analysis library.
target_include_directories(aeroasis_analysis_tests PRIVATE ${PROJECT_SOURCE_DIR}/analysis/src)
aeroasis_test_suite(data aeroasis::data SQLite::SQLite3 nlohmann_json::nlohmann_json)
aeroasis_test_suite(uplink aeroasis::uplink)
aeroasis_test_suite(apps aeroasis::vehicle aeroasis::data GDAL::GDAL)
if(TARGET aeroasis_apps_tests)
  add_dependencies(aeroasis_apps_tests aeroasis_cli)
  target_link_libraries(aeroasis_apps_tests PRIVATE aeroasis_html_report)
endif()
