#pragma once
// The recorded-flight folder the poses.csv and camera.yaml harnesses hand ReadRecordedFlight.
#include <filesystem>
#include <string>
#include <system_error>

#include "fuzz_support.hpp"

namespace aeroasis::fuzz {

// Intrinsics as FlightRecorder writes them (vehicle/src/recorded_flight.cpp).
inline constexpr const char* kCameraYaml =
    "width_px: 640\nheight_px: 480\nfx_px: 554.256\nfy_px: 554.256\ncx_px: 319.5\ncy_px: 239.5\n";

// Puts an empty file in `folder` for every image name the seed corpora use -- the frames of the
// shared real flights and the simulator's NAV_ names -- so that poses.csv rows get past "image
// file does not exist" to their fields. The images are never decoded by the readers fuzzed.
inline void AddImageFiles(const std::filesystem::path& folder) {
  namespace fs = std::filesystem;
  const auto touch = [&](const std::string& name) { WriteText(folder / name, ""); };
  for (const char* name : {"a.jpg", "b.jpg", "c.jpg", "A.JPG", "b.jpeg"}) touch(name);
  for (int i = 0; i < 10; ++i) touch("NAV_00000" + std::to_string(i) + ".jpg");
#ifdef AEROASIS_SHARED_DATA_DIR
  std::error_code ec;
  for (fs::recursive_directory_iterator it(fs::path(AEROASIS_SHARED_DATA_DIR) / "aerial", ec), end;
       !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".jpg") touch(it->path().filename().string());
  }
#endif
}

}  // namespace aeroasis::fuzz
