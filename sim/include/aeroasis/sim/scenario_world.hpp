#pragma once
// The world a scenario file sets: the body and the origin, the vehicle and its start, the clock,
// the terrain, the wind, the sensors and the cameras. Plain data, validated at load; the simulator
// builds its world from it. What the onboard autonomy is asked to do in that world (the goals, the
// mission's length, home, downlinks, the scripted route) is the mission's: mission/scenario.hpp
// reads the same file.
#include <cstdint>
#include <string>
#include <string_view>

#include "aeroasis/core/config_reader.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/sim/world_spec.hpp"

namespace aeroasis {

struct ScenarioWorld {
  std::string name;
  std::string description;
  std::string source;  // file path or "embedded:<name>", for messages
  std::string vehicle_profile = "jpl-field-aerobot";
  Ellipsoid body;   // `body: earth` (WGS84, the default) or `body: titan`
  GeoPoint origin;  // ENU origin, on the ground (alt_m: ellipsoidal height of the ground there)
  double start_altitude_m = 0;  // ellipsoidal altitude at mission start, above the origin
  double start_heading_deg = 0;
  double start_airspeed_mps = 0;
  std::string start_utc = "2008-11-15T18:00:00Z";
  std::uint64_t seed = 1;
  TerrainSpec terrain;
  WindSpec wind;
  SensorSpec sensors;
  CameraSpec nav_camera;
  CameraSpec science_camera;
};

// The world's fields of a scenario file, read from the root of `doc`; problems are recorded in the
// document (its Finish() reports them, and the keys no reader asked for). A relative orthophoto
// path is taken relative to the file, as a user would expect.
ScenarioWorld ReadScenarioWorld(const ConfigDocument& doc);

// A file that holds only a world (a test's or a benchmark's): every other key is an unknown field.
Result<ScenarioWorld> ParseScenarioWorld(std::string_view yaml_text,
                                         const std::string& source_name);

}  // namespace aeroasis
