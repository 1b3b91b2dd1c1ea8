// An OP or OPTW benchmark instance, as `aeroasis plan --optw FILE` reads it
// (ReadOrienteeringInstance parses the file's text with ParseOrienteeringInstance).
#include "aeroasis/planning/orienteering_instance.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)aeroasis::ParseOrienteeringInstance(aeroasis::fuzz::AsText(data, size), "instance.txt");
  return 0;
}
