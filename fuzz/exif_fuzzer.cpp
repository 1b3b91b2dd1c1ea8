// A JPEG's EXIF block, as `aeroasis replay|inspect DIR` reads a flight folder without poses.csv:
// ReadRecordedFlight of a folder holding only the fuzzed frame.jpg (GPS position and time from
// EXIF; intrinsics from its focal-length tags: 35 mm equivalent, focal plane resolution, or the
// crop factor of its Make/Model in lensfun's database, at the JPEG frame size).
#include "aeroasis/vehicle/recorded_flight.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const aeroasis::fuzz::ScratchFolder folder("exif");
  aeroasis::fuzz::WriteBytes(folder.path() / "frame.jpg", data, size);
  (void)aeroasis::ReadRecordedFlight(folder.path().string());
  return 0;
}
