#pragma once
#include <cmath>
// A mission scenario: the world (terrain, wind), the vehicle, its cameras and sensors, and what is
// asked of it. Plain data, validated at load; the vehicle layer and the apps interpret it.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "aeroasis/core/downlink_window.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

struct TerrainSpec {
  enum class Source { kGenerated, kOrthophoto };
  Source source = Source::kGenerated;
  // Generated worlds. "titan": methane lakes, dunes, channels, cryovolcanic flow, craters on
  // plains; "mojave": a desert of the same unit kinds with Earth colours (playa, washes, lava,
  // dunes).
  std::string style = "titan";
  std::uint64_t seed = 1;
  double extent_m = 4000.0;       // square map, centred on the scenario origin
  double resolution_m = 2.0;      // metres per cell
  double base_elevation_m = 0.0;  // ellipsoidal height of the plains
  double relief_m = 30.0;         // typical elevation range of the generated topography
  // Orthophoto worlds: an image whose pixel (0,0) is the north-west corner, north up.
  std::string orthophoto_path;
  double orthophoto_resolution_m = 1.0;
};

struct WindSpec {
  double mean_speed_mps = 0.0;
  double from_direction_deg = 0.0;     // meteorological: the direction the wind blows FROM
  double gust_stddev_mps = 0.0;        // stationary std-dev of the gust component
  double gust_timescale_s = 20.0;      // correlation time of gusts
  double spatial_variation_mps = 0.0;  // amplitude of the spatially varying component
  double spatial_scale_m = 2000.0;     // wavelength of the spatial variation
  double shift_interval_s = 0.0;       // mean time between direction shifts; 0: none
  double shift_stddev_deg = 0.0;       // size of a direction shift
  double shear_per_km = 0.0;           // fractional speed increase per km of altitude above base

  // The spread of the wind speed about the mean, along the wind: the gusts (per axis) and the
  // spatial component (its RMS over both axes), what a forecast says of the winds to expect.
  double SpeedStddevMps() const {
    return std::sqrt(gust_stddev_mps * gust_stddev_mps +
                     0.5 * spatial_variation_mps * spatial_variation_mps);
  }
};

struct CameraSpec {
  int width_px = 640;
  int height_px = 480;
  double hfov_deg = 60.0;
  int channels = 1;
  double noise_stddev = 2.0;  // pixel noise, grey levels
};

struct SensorSpec {
  double gps_noise_m = 2.0;
  double gps_dropout_rate_per_s = 0.0;  // rate at which GPS outages begin
  double gps_mean_dropout_s = 10.0;
  double compass_noise_deg = 1.0;
  double baro_noise_m = 1.0;
  double laser_noise_m = 0.2;
  double imu_gyro_noise_dps = 0.05;
  double imu_accel_noise_mps2 = 0.02;
  double anemometer_noise_mps = 0.2;
};

// One scripted step of a flight (the `sim` command flies these without a planner).
struct ScriptedActivity {
  enum class Kind { kTraverse, kImage, kStationKeep, kAltitudeChange };
  Kind kind = Kind::kTraverse;
  std::string id;
  GeoPoint target;          // alt_m used by traverse/image (0: keep current altitude)
  double tolerance_m = 30;  // image: capture radius; traverse: arrival radius
  double airspeed_mps = 0;  // 0: the profile's cruise airspeed
  double duration_s = 0;    // station-keep time
  double radius_m = 0;      // station-keep radius
};

// What the autonomous mission (`aeroasis fly`) is asked to do, beyond the world it flies in.
struct MissionSpec {
  // The ground goals, as the text of a goal file (`goals:` and its list): planning reads them, so
  // one parser serves goal files and scenarios and its errors name this scenario's fields.
  std::string goals_yaml;
  // Uplink times of the ground goals by id (absent: known at the start).
  std::vector<std::pair<std::string, double>> uplink_at_s;
  GeoPoint home;            // where the route ends (default: the origin)
  bool return_home = true;  // false: the route may end anywhere
  // The vehicle can land and power down when its charge reaches the reserve (a field aerobot;
  // not a Titan balloon): the last resort that keeps the reserve in winds stronger than planned.
  bool land_on_reserve = false;
  // [1, 1e5] m: at mission end the aerobot is this close to home (or to its end-of-mission hold).
  double home_tolerance_m = 100;
  double energy_reserve_fraction = 0.15;  // of battery capacity, never crossed by a plan
  double airspeed_mps = 0;                // commanded on traverses; 0: the vehicle's cruise
  double storage_capacity_bytes = 2e9;
  double planner_interval_s = 10;  // between planner steps (updates trigger one sooner)
  double science_interval_s = 30;  // between science-camera survey frames on traverses
  double science_start_s = 0;      // survey imaging begins (goal images are analysed from t=0)
  int max_onboard_requests = 5;    // opportunistic requests onboard analysis may raise
  // A low-altitude survey descends this far below the start altitude over its site.
  double survey_descent_m = 0;
  std::vector<DownlinkWindow> downlink;
  // The signatures onboard analysis matches against: an embedded name or a file path.
  std::string signatures = "";
};

// The accepted mission length (duration_s), for the scenario file and the --duration options.
inline constexpr double kMinMissionDurationS = 1;
inline constexpr double kMaxMissionDurationS = 1e7;

struct Scenario {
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
  double duration_s = 1800;
  double nav_frame_interval_s = 2.0;
  TerrainSpec terrain;
  WindSpec wind;
  SensorSpec sensors;
  CameraSpec nav_camera;
  CameraSpec science_camera;
  std::vector<ScriptedActivity> route;  // flown by `sim`
  MissionSpec mission;                  // flown by `fly`
};

// Loads a scenario file, or the embedded scenario of that name when `name_or_path` names one.
Result<Scenario> LoadScenario(const std::string& name_or_path);
Result<Scenario> ParseScenario(std::string_view yaml_text, const std::string& source_name);
std::vector<std::string> EmbeddedScenarioNames();

}  // namespace aeroasis
