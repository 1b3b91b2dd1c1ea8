// camera.yaml of a recorded flight (the intrinsics `aeroasis sim` writes), as `aeroasis replay`
// reads it: ReadRecordedFlight of a folder holding one valid poses.csv row, its image file and the
// fuzzed camera.yaml.
#include "aeroasis/vehicle/recorded_flight.hpp"
#include "flight_folder.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const aeroasis::fuzz::ScratchFolder folder("camera");
  static const bool prepared = [] {
    aeroasis::fuzz::WriteText(folder.path() / "a.jpg", "");
    aeroasis::fuzz::WriteText(
        folder.path() / "poses.csv",
        "filename,lat,lon,alt,timestamp,yaw\na.jpg,34.6,-117.38,1200,2008-11-15T18:00:00Z,90\n");
    return true;
  }();
  (void)prepared;
  aeroasis::fuzz::WriteBytes(folder.path() / "camera.yaml", data, size);
  (void)aeroasis::ReadRecordedFlight(folder.path().string());
  return 0;
}
