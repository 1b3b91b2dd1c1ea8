// A downlink manifest sent back by the ground, as `aeroasis downlink ack --manifest FILE` reads
// it (ReadManifestFile parses the file's text with ParseManifest).
#include "aeroasis/data/downlink.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)aeroasis::ParseManifest(aeroasis::fuzz::AsText(data, size), "manifest.json");
  return 0;
}
