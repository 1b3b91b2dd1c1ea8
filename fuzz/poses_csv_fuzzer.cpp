// poses.csv of a recorded flight, as `aeroasis replay|inspect DIR` reads it: ReadRecordedFlight of
// a folder holding the fuzzed poses.csv, a valid camera.yaml and the image files it may name.
#include "aeroasis/vehicle/recorded_flight.hpp"
#include "flight_folder.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const aeroasis::fuzz::ScratchFolder folder("poses");
  static const bool prepared = [] {
    aeroasis::fuzz::AddImageFiles(folder.path());
    aeroasis::fuzz::WriteText(folder.path() / "camera.yaml", aeroasis::fuzz::kCameraYaml);
    return true;
  }();
  (void)prepared;
  aeroasis::fuzz::WriteBytes(folder.path() / "poses.csv", data, size);
  (void)aeroasis::ReadRecordedFlight(folder.path().string());
  return 0;
}
