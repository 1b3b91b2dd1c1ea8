#pragma once
// Small worlds for tests: a flat terrain and a scenario around it, built in code so tests need no
// files and run in milliseconds.
#include <memory>

#include "aeroasis/sim/scenario_world.hpp"
#include "aeroasis/sim/simulated_aerobot.hpp"
#include "aeroasis/sim/terrain.hpp"

namespace aeroasis::testing {

inline ScenarioWorld FlatWorldScenario(double wind_speed_mps, double wind_from_deg) {
  ScenarioWorld s;
  s.name = "test";
  s.source = "test";
  s.vehicle_profile = "jpl-field-aerobot";
  s.origin = {34.6, -117.38, 850.0};
  s.start_altitude_m = 1050.0;
  s.start_heading_deg = 90.0;
  s.start_airspeed_mps = 8.0;
  s.seed = 3;
  s.wind.mean_speed_mps = wind_speed_mps;
  s.wind.from_direction_deg = wind_from_deg;
  s.sensors.gps_dropout_rate_per_s = 0.0;
  s.nav_camera = {160, 120, 50.0, 1, 0.0};
  s.science_camera = {200, 150, 75.0, 3, 0.0};
  return s;
}

// A flat map at the origin's ground height with a gentle albedo gradient.
inline std::shared_ptr<const Terrain> FlatTerrain(const LocalFrame& frame, double extent_m = 2000,
                                                  double resolution_m = 10) {
  const int n = static_cast<int>(extent_m / resolution_m);
  auto t = std::make_shared<Terrain>(frame, -extent_m / 2, extent_m / 2, resolution_m, n, n, 3);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      t->elevation(c, r) = 0.0f;
      for (int b = 0; b < 3; ++b) t->albedo(c, r, b) = 0.3f + 0.4f * c / n;
      t->unit(c, r) = TerrainUnit::kPlains;
    }
  }
  return t;
}

inline std::unique_ptr<SimulatedAerobot> MakeAerobot(const ScenarioWorld& s,
                                                     double extent_m = 2000) {
  const LocalFrame frame(s.origin, s.body);
  auto aerobot = SimulatedAerobot::FromScenario(s, FlatTerrain(frame, extent_m, extent_m / 200));
  return std::move(*aerobot);
}

}  // namespace aeroasis::testing
