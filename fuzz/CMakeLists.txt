# libFuzzer harnesses, one per parser of outside data (configured only with -DAEROASIS_FUZZ=ON and
# clang; scripts/fuzz.sh builds and runs them). Each links the module that owns the parser.
function(aeroasis_fuzzer name)
  add_executable(fuzz_${name} ${name}_fuzzer.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN} aeroasis_warnings)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${name} PRIVATE
    AEROASIS_SHARED_DATA_DIR="${AEROASIS_SHARED_DATA_DIR}")
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set_property(GLOBAL APPEND PROPERTY AEROASIS_FUZZERS fuzz_${name})
endfunction()

aeroasis_fuzzer(scenario aeroasis::mission)
aeroasis_fuzzer(goals aeroasis::planning)
aeroasis_fuzzer(signatures aeroasis::analysis)
aeroasis_fuzzer(orienteering aeroasis::planning)
aeroasis_fuzzer(manifest aeroasis::data)
aeroasis_fuzzer(poses_csv aeroasis::vehicle)
aeroasis_fuzzer(camera_yaml aeroasis::vehicle)
aeroasis_fuzzer(exif aeroasis::vehicle)
aeroasis_fuzzer(image aeroasis::vehicle)
aeroasis_fuzzer(uplink aeroasis::uplink)

get_property(fuzzers GLOBAL PROPERTY AEROASIS_FUZZERS)
add_custom_target(aeroasis_fuzzers DEPENDS ${fuzzers})
