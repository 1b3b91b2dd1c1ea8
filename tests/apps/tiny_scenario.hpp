#pragma once
// A one-minute scenario on a small generated terrain: fast enough for CLI tests of sim, replay
// and fly.
namespace aeroasis::testing {

inline constexpr const char* kTinyScenario = R"(name: tiny
vehicle: jpl-field-aerobot
seed: 5
duration_s: 60
nav_frame_interval_s: 5
origin: {lat_deg: 34.6, lon_deg: -117.38, alt_m: 850}
start: {alt_m: 1050, heading_deg: 90, airspeed_mps: 8}
terrain: {source: generated, style: mojave, seed: 3, extent_m: 1500, resolution_m: 3, base_elevation_m: 850}
wind: {mean_speed_mps: 4, from_direction_deg: 270, gust_stddev_mps: 1}
cameras:
  navigation: {width_px: 160, height_px: 120, hfov_deg: 50}
  science: {width_px: 200, height_px: 150}
route:
  - {id: goal-a, kind: image, lat_deg: 34.6005, lon_deg: -117.3750, tolerance_m: 30}
)";

}  // namespace aeroasis::testing
