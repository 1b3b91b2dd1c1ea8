#pragma once
// What a recorded flight's folder says about itself beyond what the ReplayVehicle reads: whether
// its camera is on a gimbal, whether its yaw is the GPS course, which images it does not list.
#include <filesystem>
#include <string>
#include <vector>

#include "aeroasis/vehicle/recorded_flight.hpp"

namespace aeroasis {

// The recording's camera is on a gimbal when its poses.csv carries gimbal angles (DJI).
bool HasGimbalColumns(const std::filesystem::path& directory);

// Whether the recorded yaw is the GPS course over ground (SenseFly: yaw equals gps_track_deg on
// every row): that heading is GPS, and must not stand in for a compass when GPS is denied.
bool YawIsGpsCourse(const std::filesystem::path& directory);

// Images in the folder that the flight does not list: with a poses.csv, a JPEG without a row has
// no pose, and cannot be navigated with; the user should hear of it, not find it missing.
std::vector<std::string> UnlistedImages(const RecordedFlight& flight);

}  // namespace aeroasis
