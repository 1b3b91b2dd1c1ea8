#pragma once
// What a recorded flight folder holds, read through the ReplayVehicle as a replay would read it,
// so a user can check a folder before replaying it (`aeroasis inspect`).
#include <string>
#include <vector>

#include "aeroasis/vehicle/replay_vehicle.hpp"

namespace aeroasis {

struct FlightInspection {
  double duration_s = 0;        // from the first frame to the last
  double track_length_m = 0;    // along the recorded positions, on the body's surface
  bool images_checked = false;  // every frame decoded (below); else images were not read
  int images_decoded = 0;
  std::vector<std::string> bad_images;  // each a message naming the file
};

// `decode_images`: every frame is captured and decoded (the replay ends at the last frame).
FlightInspection InspectRecordedFlight(ReplayVehicle& replay, bool decode_images);

// {"directory", "pose_source", "frames", "timestamps_utc", "duration_s", "track_length_m",
//  "first": {"file", "lat", "lon"}, "intrinsics": {...} (when known), "intrinsics_note",
//  "images_decoded", "bad_images" (when checked)}, indented by two.
std::string FlightInspectionJson(const RecordedFlight& flight, const FlightInspection& inspection);
// The same for a reader: a line of figures, the intrinsics' note, one line per bad image.
std::string FlightInspectionText(const RecordedFlight& flight, const FlightInspection& inspection);

}  // namespace aeroasis
