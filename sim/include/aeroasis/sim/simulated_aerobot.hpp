#pragma once
// The simulated aerobot behind the Vehicle interface: point-mass flight dynamics with airspeed,
// acceleration, turn-rate and climb limits in a seeded wind field (ground velocity = air velocity
// + wind), an energy model, noisy and faulty sensors, and two cameras that render the terrain
// under the true pose. Its guidance flies on the true state (it stands for the autopilot's inner
// loops); everything it reports goes through its sensors.
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/sim/camera.hpp"
#include "aeroasis/sim/scenario_world.hpp"
#include "aeroasis/sim/terrain.hpp"
#include "aeroasis/sim/wind.hpp"
#include "aeroasis/vehicle/profile.hpp"
#include "aeroasis/vehicle/vehicle.hpp"

namespace aeroasis {

struct TrueVehicleState {
  MissionTime t = 0;
  Eigen::Vector3d position_enu_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_enu_mps = Eigen::Vector3d::Zero();  // over the ground
  Attitude attitude;
  double airspeed_mps = 0;
  double turn_rate_dps = 0;
  double climb_rate_mps = 0;
  Eigen::Vector3d wind_enu_mps = Eigen::Vector3d::Zero();
  double height_agl_m = 0;
  double battery_soc = 1;
  double energy_used_wh = 0;  // drawn by all loads since start
  double power_w = 0;
  double distance_flown_m = 0;  // over the ground
  bool battery_depleted = false;
};

// Ranges, units and descriptions: Parameters() (simulated_aerobot.cpp).
struct SimulatedAerobotOptions {
  double integration_step_s = 0.05;
  // Proportional gains of the autopilot's inner loops.
  double heading_gain_per_s = 0.8;
  double station_keep_gain_per_s = 0.02;
  double wind_estimate_timescale_s = 3.0;  // the autopilot's low-pass of the measured wind
  static const ParameterTable<SimulatedAerobotOptions>& Parameters();
  Status Validate(std::string_view source = "simulated aerobot") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

class SimulatedAerobot final : public Vehicle {
 public:
  // Builds the aerobot of a scenario: its profile, wind, sensors and cameras, starting at the
  // scenario's start altitude over the origin. The terrain is shared with whoever else needs it.
  static Result<std::unique_ptr<SimulatedAerobot>> FromScenario(
      const ScenarioWorld& scenario, std::shared_ptr<const Terrain> terrain,
      SimulatedAerobotOptions options = {});

  SimulatedAerobot(VehicleProfile profile, const ScenarioWorld& scenario,
                   std::shared_ptr<const Terrain> terrain, SimulatedAerobotOptions options);

  CommandAck GoTo(const GoToCommand& command) override;
  CommandAck StationKeep(const StationKeepCommand& command) override;
  CommandAck ChangeAltitude(const AltitudeCommand& command) override;
  CommandAck Hold() override;
  // In place (the descent is not modelled); from then on nothing moves and nothing draws power.
  CommandAck Land() override;
  Result<CapturedImage> Capture(CameraId camera) override;
  // The sonde falls through the simulated wind at the profile's descent rate until it meets the
  // terrain; its whole descent is computed at release.
  Result<SondeDescent> ReleaseSonde() override;
  Telemetry GetTelemetry() const override;
  void AdvanceTo(MissionTime t) override;
  const LocalFrame& frame() const override { return frame_; }

  // Simulation-only views, for recording truth and for tests; the onboard stack never sees them.
  const TrueVehicleState& truth() const { return truth_; }
  const WindField& wind() const { return wind_; }
  const VehicleProfile& profile() const { return profile_; }
  const Terrain& terrain() const { return *terrain_; }
  const CameraModel& camera(CameraId id) const;
  // Forces a GPS outage of this length starting now (fault injection for tests and scenarios).
  void InjectGpsOutage(double duration_s);
  // Loses this fraction of the battery's capacity now (a failed cell): the next telemetry reads
  // lower than any plan predicted.
  void InjectBatteryLoss(double fraction_of_capacity);
  // From now on the wind blows `gain` times as hard as its field says (a wind stronger than
  // any forecast): the planner meets it only through its estimate.
  void InjectWindGain(double gain);
  // `camera` fails now (a dead sensor head or its link) for duration_s seconds; an infinite
  // duration fails it for good. While failed, Capture(camera) returns an error naming the camera
  // and when it failed, renders nothing and draws no capture energy; the other camera and every
  // other sensor go on. Deterministic: no random draw.
  void InjectCameraFailure(CameraId camera, double duration_s);
  bool CameraFailed(CameraId camera) const;
  // A gust: for duration_s from now, a uniform wind of speed_mps blowing from from_direction_deg
  // (compass, where it comes from) adds to the field's wind. Above the profile's maximum airspeed
  // no guidance can hold the aerobot: it is blown downwind until the gust ends.
  void InjectGust(double speed_mps, double from_direction_deg, double duration_s);

 private:
  void Step(double dt_s);
  void SampleSensors();
  double TerrainElevationBelow() const;
  std::optional<std::string> CheckTarget(const GeoPoint& p, const char* what) const;

  VehicleProfile profile_;
  LocalFrame frame_;
  std::shared_ptr<const Terrain> terrain_;
  TerrainRenderer renderer_;  // both cameras' frames, sharing their terrain lookups
  SimulatedAerobotOptions options_;
  SensorSpec sensor_spec_;
  WindField wind_;
  CameraModel nav_camera_;
  CameraModel science_camera_;
  Rng sensor_rng_;
  Rng camera_rng_;
  Rng attitude_rng_;

  TrueVehicleState truth_;
  GuidanceMode mode_ = GuidanceMode::kIdle;
  Eigen::Vector3d target_enu_m_ = Eigen::Vector3d::Zero();
  double target_radius_m_ = 0;
  double commanded_airspeed_mps_ = 0;
  double commanded_heading_deg_ = 0;
  double target_altitude_m_ = 0;
  double climb_rate_limit_mps_ = 0;
  bool goto_arrived_ = false;
  Eigen::Vector2d wind_estimate_en_mps_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d attitude_disturbance_deg_ = Eigen::Vector2d::Zero();  // pitch, roll
  double gps_outage_until_s_ = -1;
  double wind_gain_ = 1;
  Eigen::Vector3d gust_enu_mps_ = Eigen::Vector3d::Zero();
  double gust_until_s_ = -1;
  // Per camera (CameraId as the index): failed from, until (-1: working).
  std::array<double, 2> camera_failed_since_s_ = {-1, -1};
  std::array<double, 2> camera_failed_until_s_ = {-1, -1};
  Eigen::Vector2d gps_bias_en_m_ = Eigen::Vector2d::Zero();
  double baro_bias_m_ = 0;
  Eigen::Vector3d last_velocity_enu_mps_ = Eigen::Vector3d::Zero();
  double last_sensor_t_ = 0;
  Telemetry telemetry_;
  int sondes_remaining_ = 0;
};

}  // namespace aeroasis
