cmake_minimum_required(VERSION 3.25)
project(aeroasis VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AEROASIS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(AEROASIS_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(AEROASIS_FUZZ "Build the libFuzzer harnesses of fuzz/ (needs clang)" OFF)

# Several build folders over one checkout (sanitizer, release) share compiles when ccache is there.
find_program(AEROASIS_CCACHE ccache)
if(AEROASIS_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${AEROASIS_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d ximgproc stitching video)
find_package(Ceres 2 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(GeographicLib REQUIRED)
find_package(tl-expected REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(exiv2 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(GDAL CONFIG REQUIRED)  # GeoTIFF exports (perception) and their tests
find_package(Threads REQUIRED)

add_library(aeroasis_warnings INTERFACE)
target_compile_options(aeroasis_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                   -Wnon-virtual-dtor -Wno-missing-field-initializers
                                                   # GCC 12 misreports std::string concatenation
                                                   # at -O2 (GCC bug 105329).
                                                   $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
if(AEROASIS_SANITIZE)
  target_compile_options(aeroasis_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(aeroasis_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(AEROASIS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "AEROASIS_FUZZ needs clang's libFuzzer: configure with "
                        "-DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz.sh does)")
  endif()
  # Every library is instrumented for coverage, so the fuzzers are guided through the parsers;
  # any undefined behaviour stops the run like a crash.
  target_compile_options(aeroasis_warnings INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                                                     -fno-sanitize-recover=undefined
                                                     -fno-omit-frame-pointer)
  target_link_options(aeroasis_warnings INTERFACE -fsanitize=address,undefined)
endif()

# One library target per module: public headers in <module>/include, internals in <module>/src.
function(aeroasis_module name)
  cmake_parse_arguments(ARG "" "" "PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  if(NOT sources)
    message(FATAL_ERROR "module ${name} has no sources in ${CMAKE_CURRENT_SOURCE_DIR}/src")
  endif()
  add_library(aeroasis_${name} STATIC ${sources})
  add_library(aeroasis::${name} ALIAS aeroasis_${name})
  target_include_directories(aeroasis_${name}
    PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(aeroasis_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS}
                        aeroasis_warnings)
endfunction()

add_subdirectory(core)
add_subdirectory(report)
add_subdirectory(vehicle)
add_subdirectory(sim)
add_subdirectory(data)
add_subdirectory(uplink)
add_subdirectory(exec)
add_subdirectory(planning)
add_subdirectory(perception)
add_subdirectory(analysis)
add_subdirectory(mission)
add_subdirectory(replay)
add_subdirectory(campaign)
add_subdirectory(apps)

get_filename_component(AEROASIS_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
add_subdirectory(bench)
if(AEROASIS_FUZZ)
  add_subdirectory(fuzz)
endif()

if(AEROASIS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
