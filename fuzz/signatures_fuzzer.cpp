// A signature file, as `aeroasis analyze --signatures FILE` and a scenario's mission.signatures
// read it (LoadSignatures parses the file's text with ParseSignatures).
#include "aeroasis/analysis/signatures.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)aeroasis::ParseSignatures(std::string(aeroasis::fuzz::AsText(data, size)), "sigs.yaml");
  return 0;
}
