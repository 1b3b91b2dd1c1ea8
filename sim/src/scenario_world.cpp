#include "aeroasis/sim/scenario_world.hpp"

#include <fmt/format.h>

#include <filesystem>

namespace aeroasis {

namespace {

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

}  // namespace

ScenarioWorld ReadScenarioWorld(const ConfigDocument& doc) {
  const ConfigNode root = doc.Root();
  ScenarioWorld w;
  w.source = doc.source();
  w.name = root.String("name");
  w.description = root.String("description", "");
  w.vehicle_profile = root.Choice("vehicle", {"jpl-field-aerobot", "titan-aerobot"});
  w.body = root.Choice("body", {"earth", "titan"}, "earth") == "titan" ? Ellipsoid::Titan()
                                                                       : Ellipsoid::Wgs84();
  w.seed = root.Seed("seed", 1);
  w.start_utc = root.String("start_utc", w.start_utc);
  w.origin = ReadGeoPoint(root.Child("origin"), 0.0);
  const ConfigNode start = root.Child("start");
  w.start_altitude_m = start.Number("alt_m", -1000, 20000);
  w.start_heading_deg = start.Number("heading_deg", 0, 360, 0.0);
  w.start_airspeed_mps = start.Number("airspeed_mps", 0, 100, 0.0);
  w.terrain = ReadTerrain(root.Child("terrain"));
  w.wind = ReadWind(root.Child("wind"));
  if (auto sensors = root.OptionalChild("sensors")) w.sensors = ReadSensors(*sensors);
  const ConfigNode cameras = root.Child("cameras");
  CameraSpec nav_defaults;
  CameraSpec science_defaults{1024, 768, 75.0, 3, 2.0};
  w.nav_camera = ReadCamera(cameras.Child("navigation"), nav_defaults);
  w.science_camera = ReadCamera(cameras.Child("science"), science_defaults);
  if (w.terrain.source == TerrainSpec::Source::kOrthophoto &&
      std::filesystem::path(w.terrain.orthophoto_path).is_relative() &&
      std::filesystem::exists(w.source)) {
    w.terrain.orthophoto_path =
        (std::filesystem::path(w.source).parent_path() / w.terrain.orthophoto_path).string();
  }
  return w;
}

Result<ScenarioWorld> ParseScenarioWorld(std::string_view yaml_text,
                                         const std::string& source_name) {
  auto doc = ConfigDocument::Parse(yaml_text, source_name);
  if (!doc) return tl::unexpected(doc.error());
  ScenarioWorld w = ReadScenarioWorld(*doc);
  if (auto status = doc->Finish(); !status) return tl::unexpected(status.error());
  return w;
}

}  // namespace aeroasis
