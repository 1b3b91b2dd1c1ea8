#include "aeroasis/sim/scenario.hpp"

#include <fmt/format.h>

#include <filesystem>

#include "aeroasis/core/config_reader.hpp"
#include "aeroasis/core/read_file.hpp"

namespace aeroasis {

// Defined in the generated embedded_scenarios.cpp.
const std::vector<std::pair<std::string_view, std::string_view>>& EmbeddedScenarioTexts();

namespace {

GeoPoint ReadGeoPoint(const ConfigNode& n, double default_alt_m) {
  GeoPoint p;
  p.lat_deg = n.Number("lat_deg", -90, 90);
  p.lon_deg = n.Number("lon_deg", -180, 180);
  p.alt_m = n.Number("alt_m", -1000, 20000, default_alt_m);
  return p;
}

TerrainSpec ReadTerrain(const ConfigNode& n) {
  TerrainSpec t;
  const std::string source = n.Choice("source", {"generated", "orthophoto"});
  t.base_elevation_m = n.Number("base_elevation_m", -1000, 10000, 0.0);
  if (source == "generated") {
    t.source = TerrainSpec::Source::kGenerated;
    t.style = n.Choice("style", {"titan", "mojave"});
    t.seed = n.Seed("seed", 1);
    t.extent_m = n.Number("extent_m", 100, 200000);
    t.resolution_m = n.Number("resolution_m", 0.1, 1000);
    t.relief_m = n.Number("relief_m", 0, 5000, t.relief_m);
    if (t.extent_m / t.resolution_m > 8192) {
      n.Reject("resolution_m", "at most 8192 cells across (extent_m / resolution_m)",
               fmt::format("{:.0f} cells", t.extent_m / t.resolution_m));
    }
  } else {
    t.source = TerrainSpec::Source::kOrthophoto;
    t.orthophoto_path = n.String("orthophoto_path");
    t.orthophoto_resolution_m = n.Number("orthophoto_resolution_m", 0.01, 1000);
  }
  return t;
}

WindSpec ReadWind(const ConfigNode& n) {
  WindSpec w;
  w.mean_speed_mps = n.Number("mean_speed_mps", 0, 60);
  w.from_direction_deg = n.Number("from_direction_deg", 0, 360);
  w.gust_stddev_mps = n.Number("gust_stddev_mps", 0, 30, 0.0);
  w.gust_timescale_s = n.Number("gust_timescale_s", 0.5, 3600, w.gust_timescale_s);
  w.spatial_variation_mps = n.Number("spatial_variation_mps", 0, 30, 0.0);
  w.spatial_scale_m = n.Number("spatial_scale_m", 10, 1e6, w.spatial_scale_m);
  w.shift_interval_s = n.Number("shift_interval_s", 0, 1e6, 0.0);
  w.shift_stddev_deg = n.Number("shift_stddev_deg", 0, 180, 0.0);
  w.shear_per_km = n.Number("shear_per_km", -1, 10, 0.0);
  return w;
}

SensorSpec ReadSensors(const ConfigNode& n) {
  SensorSpec s;
  s.gps_noise_m = n.Number("gps_noise_m", 0, 100, s.gps_noise_m);
  s.gps_dropout_rate_per_s = n.Number("gps_dropout_rate_per_s", 0, 1, s.gps_dropout_rate_per_s);
  s.gps_mean_dropout_s = n.Number("gps_mean_dropout_s", 0, 3600, s.gps_mean_dropout_s);
  s.compass_noise_deg = n.Number("compass_noise_deg", 0, 45, s.compass_noise_deg);
  s.baro_noise_m = n.Number("baro_noise_m", 0, 100, s.baro_noise_m);
  s.laser_noise_m = n.Number("laser_noise_m", 0, 100, s.laser_noise_m);
  s.imu_gyro_noise_dps = n.Number("imu_gyro_noise_dps", 0, 10, s.imu_gyro_noise_dps);
  s.imu_accel_noise_mps2 = n.Number("imu_accel_noise_mps2", 0, 10, s.imu_accel_noise_mps2);
  s.anemometer_noise_mps = n.Number("anemometer_noise_mps", 0, 10, s.anemometer_noise_mps);
  return s;
}

CameraSpec ReadCamera(const ConfigNode& n, CameraSpec defaults) {
  CameraSpec c = defaults;
  c.width_px = static_cast<int>(n.Integer("width_px", 16, 8192, c.width_px));
  c.height_px = static_cast<int>(n.Integer("height_px", 16, 8192, c.height_px));
  c.hfov_deg = n.Number("hfov_deg", 1, 150, c.hfov_deg);
  c.channels = static_cast<int>(n.Integer("channels", 1, 3, c.channels));
  if (c.channels == 2) n.Reject("channels", "1 (grey) or 3 (colour)", "2");
  c.noise_stddev = n.Number("noise_stddev", 0, 64, c.noise_stddev);
  return c;
}

ScriptedActivity ReadActivity(const ConfigNode& n) {
  ScriptedActivity a;
  a.id = n.String("id");
  const std::string kind = n.Choice("kind", {"traverse", "image", "station_keep", "altitude"});
  if (kind == "altitude") {
    a.kind = ScriptedActivity::Kind::kAltitudeChange;
    a.target.alt_m = n.Number("alt_m", -1000, 20000);
    return a;
  }
  a.target = ReadGeoPoint(n, 0.0);
  a.airspeed_mps = n.Number("airspeed_mps", 0, 100, 0.0);
  if (kind == "traverse") {
    a.kind = ScriptedActivity::Kind::kTraverse;
    a.tolerance_m = n.Number("tolerance_m", 0.1, 100000, 50.0);
  } else if (kind == "image") {
    a.kind = ScriptedActivity::Kind::kImage;
    a.tolerance_m = n.Number("tolerance_m", 0.1, 100000);
  } else {
    a.kind = ScriptedActivity::Kind::kStationKeep;
    a.radius_m = n.Number("radius_m", 1, 100000);
    a.duration_s = n.Number("duration_s", 0, 1e7);
  }
  return a;
}

MissionSpec ReadMission(const ConfigNode& root, const Scenario& s) {
  MissionSpec m;
  m.home = s.origin;
  m.home.alt_m = 0;
  m.goals_yaml = root.SubtreeYaml("goals").value_or("");
  const auto n = root.OptionalChild("mission");
  if (!n) return m;
  if (auto home = n->OptionalChild("home")) m.home = ReadGeoPoint(*home, 0.0);
  m.return_home = n->Bool("return_home", true);
  m.land_on_reserve = n->Bool("land_on_reserve", false);
  m.home_tolerance_m = n->Number("home_tolerance_m", 1, 1e5, m.home_tolerance_m);
  m.energy_reserve_fraction =
      n->Number("energy_reserve_fraction", 0, 0.9, m.energy_reserve_fraction);
  m.airspeed_mps = n->Number("airspeed_mps", 0, 100, 0.0);
  m.storage_capacity_bytes = n->Number("storage_capacity_mb", 1, 1e9, 2000) * 1e6;
  m.planner_interval_s = n->Number("planner_interval_s", 0.1, 3600, m.planner_interval_s);
  m.science_interval_s = n->Number("science_interval_s", 0, 86400, m.science_interval_s);
  m.science_start_s = n->Number("science_start_s", 0, 1e7, 0.0);
  m.max_onboard_requests =
      static_cast<int>(n->Integer("max_onboard_requests", 0, 1000, m.max_onboard_requests));
  m.survey_descent_m = n->Number("survey_descent_m", 0, 1e5, m.survey_descent_m);
  m.signatures = n->String("signatures", "");
  for (const ConfigNode& u : n->List("uplinks", false)) {
    m.uplink_at_s.emplace_back(u.String("goal"), u.Number("at_s", 0, s.duration_s));
  }
  for (const ConfigNode& d : n->List("downlink", false)) {
    DownlinkWindow pass;
    pass.start_s = d.Number("start_s", 0, 1e9);
    pass.end_s = d.Number("end_s", 0, 1e9);
    if (pass.end_s <= pass.start_s) {
      d.Reject("end_s", "a time after start_s", fmt::format("{}", pass.end_s));
    }
    pass.rate_bytes_per_s = d.Number("rate_kbps", 1e-3, 1e9) * 1000 / 8;
    m.downlink.push_back(pass);
  }
  return m;
}

}  // namespace

Result<Scenario> ParseScenario(std::string_view yaml_text, const std::string& source_name) {
  auto doc = ConfigDocument::Parse(yaml_text, source_name);
  if (!doc) return tl::unexpected(doc.error());
  const ConfigNode root = doc->Root();
  Scenario s;
  s.source = source_name;
  s.name = root.String("name");
  s.description = root.String("description", "");
  s.vehicle_profile = root.Choice("vehicle", {"jpl-field-aerobot", "titan-aerobot"});
  s.body = root.Choice("body", {"earth", "titan"}, "earth") == "titan" ? Ellipsoid::Titan()
                                                                       : Ellipsoid::Wgs84();
  s.seed = root.Seed("seed", 1);
  s.start_utc = root.String("start_utc", s.start_utc);
  s.duration_s = root.Number("duration_s", kMinMissionDurationS, kMaxMissionDurationS);
  s.nav_frame_interval_s = root.Number("nav_frame_interval_s", 0.1, 3600, s.nav_frame_interval_s);
  s.origin = ReadGeoPoint(root.Child("origin"), 0.0);
  const ConfigNode start = root.Child("start");
  s.start_altitude_m = start.Number("alt_m", -1000, 20000);
  s.start_heading_deg = start.Number("heading_deg", 0, 360, 0.0);
  s.start_airspeed_mps = start.Number("airspeed_mps", 0, 100, 0.0);
  s.terrain = ReadTerrain(root.Child("terrain"));
  s.wind = ReadWind(root.Child("wind"));
  if (auto sensors = root.OptionalChild("sensors")) s.sensors = ReadSensors(*sensors);
  const ConfigNode cameras = root.Child("cameras");
  CameraSpec nav_defaults;
  CameraSpec science_defaults{1024, 768, 75.0, 3, 2.0};
  s.nav_camera = ReadCamera(cameras.Child("navigation"), nav_defaults);
  s.science_camera = ReadCamera(cameras.Child("science"), science_defaults);
  for (const ConfigNode& item : root.List("route", false)) s.route.push_back(ReadActivity(item));
  s.mission = ReadMission(root, s);
  if (auto status = doc->Finish(); !status) return tl::unexpected(status.error());
  // Relative paths in a scenario file are relative to the file, as a user would expect.
  if (s.terrain.source == TerrainSpec::Source::kOrthophoto &&
      std::filesystem::path(s.terrain.orthophoto_path).is_relative() &&
      std::filesystem::exists(source_name)) {
    s.terrain.orthophoto_path =
        (std::filesystem::path(source_name).parent_path() / s.terrain.orthophoto_path).string();
  }
  return s;
}

std::vector<std::string> EmbeddedScenarioNames() {
  std::vector<std::string> names;
  for (const auto& [name, text] : EmbeddedScenarioTexts()) names.emplace_back(name);
  return names;
}

Result<Scenario> LoadScenario(const std::string& name_or_path) {
  for (const auto& [name, text] : EmbeddedScenarioTexts()) {
    if (name == name_or_path) return ParseScenario(text, fmt::format("embedded:{}", name));
  }
  std::error_code ec;
  if (!std::filesystem::exists(name_or_path, ec)) {
    std::string known;
    for (const auto& n : EmbeddedScenarioNames()) known += (known.empty() ? "" : ", ") + n;
    return Fail(fmt::format("scenario '{}': not an embedded scenario ({}) nor a readable file",
                            name_or_path, known));
  }
  auto text = ReadWholeFile(name_or_path);  // a folder or an unreadable file says so
  if (!text) return tl::unexpected(text.error());
  return ParseScenario(*text, name_or_path);
}

}  // namespace aeroasis
