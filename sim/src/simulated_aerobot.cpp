#include "aeroasis/sim/simulated_aerobot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>

namespace aeroasis {
namespace {

// Specific force and attitude are derived from the last step's motion; this keeps the IMU honest
// without a full rigid-body model.
constexpr double kMaxRollDeg = 25.0;
constexpr double kAttitudeDisturbanceSd = 1.5;  // deg, gust-induced pitch/roll wander
constexpr double kAttitudeDisturbanceTimescaleS = 4.0;
constexpr double kGpsBiasTimescaleS = 120.0;
// Within this distance the go-to point counts as reached.
constexpr double kOverPointM = 2.0;

double Clamp(double v, double lo, double hi) { return std::min(hi, std::max(lo, v)); }

// Where a camera's failure times are kept.
std::size_t CameraIndex(CameraId id) { return id == CameraId::kScience ? 1 : 0; }

}  // namespace

const ParameterTable<SimulatedAerobotOptions>& SimulatedAerobotOptions::Parameters() {
  using O = SimulatedAerobotOptions;
  using R = ParameterRange;
  static const ParameterTable<O> table({
      {"integration_step_s", &O::integration_step_s, R::OpenClosed(0, 1), "s",
       "the dynamics' integration step"},
      {"heading_gain_per_s", &O::heading_gain_per_s, R::OpenClosed(0, 100), "1/s",
       "the autopilot's heading loop gain"},
      {"station_keep_gain_per_s", &O::station_keep_gain_per_s, R::OpenClosed(0, 100), "1/s",
       "the autopilot's station-keeping loop gain (four times it outside the radius)"},
      {"wind_estimate_timescale_s", &O::wind_estimate_timescale_s, R::Closed(0, 3600), "s",
       "the autopilot's low-pass of the measured wind"},
  });
  return table;
}

Status SimulatedAerobotOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

Result<std::unique_ptr<SimulatedAerobot>> SimulatedAerobot::FromScenario(
    const ScenarioWorld& scenario, std::shared_ptr<const Terrain> terrain,
    SimulatedAerobotOptions options) {
  auto profile = VehicleProfile::Named(scenario.vehicle_profile);
  if (!profile)
    return Fail(fmt::format("{}: vehicle: {}", scenario.source, profile.error().message));
  if (auto valid = profile->Validate(); !valid)
    return Fail(fmt::format("{}: vehicle: {}", scenario.source, valid.error().message));
  if (auto valid = options.Validate(); !valid) return tl::unexpected(valid.error());
  assert(terrain);
  return std::make_unique<SimulatedAerobot>(*profile, scenario, std::move(terrain), options);
}

SimulatedAerobot::SimulatedAerobot(VehicleProfile profile, const ScenarioWorld& scenario,
                                   std::shared_ptr<const Terrain> terrain,
                                   SimulatedAerobotOptions options)
    : profile_(std::move(profile)),
      frame_(terrain->frame()),
      terrain_(std::move(terrain)),
      renderer_(*terrain_),
      options_(options),
      sensor_spec_(scenario.sensors),
      wind_(scenario.wind, Rng(scenario.seed).Fork("wind").seed(), scenario.origin.alt_m),
      nav_camera_(CameraModel::DownLooking(scenario.nav_camera)),
      science_camera_(CameraModel::DownLooking(scenario.science_camera)),
      sensor_rng_(Rng(scenario.seed).Fork("sensors")),
      camera_rng_(Rng(scenario.seed).Fork("cameras")),
      attitude_rng_(Rng(scenario.seed).Fork("attitude")) {
  truth_.position_enu_m =
      frame_.ToEnu({scenario.origin.lat_deg, scenario.origin.lon_deg, scenario.start_altitude_m});
  truth_.attitude.yaw_deg = scenario.start_heading_deg;
  truth_.airspeed_mps = Clamp(scenario.start_airspeed_mps, 0.0, profile_.max_airspeed_mps);
  commanded_airspeed_mps_ = truth_.airspeed_mps;
  commanded_heading_deg_ = scenario.start_heading_deg;
  target_altitude_m_ = truth_.position_enu_m.z();
  climb_rate_limit_mps_ = profile_.max_climb_rate_mps;
  truth_.wind_enu_mps = wind_.Wind(truth_.position_enu_m, 0.0);
  wind_estimate_en_mps_ = truth_.wind_enu_mps.head<2>();
  const Eigen::Vector2d air = UnitVectorOfHeading(truth_.attitude.yaw_deg) * truth_.airspeed_mps;
  truth_.velocity_enu_mps << air + truth_.wind_enu_mps.head<2>(), 0.0;
  last_velocity_enu_mps_ = truth_.velocity_enu_mps;
  sondes_remaining_ = profile_.sonde_count;
  truth_.height_agl_m = truth_.position_enu_m.z() - TerrainElevationBelow();
  truth_.power_w =
      profile_.FlightPowerW(truth_.airspeed_mps, frame_.ToGeo(truth_.position_enu_m).alt_m, 0);
  SampleSensors();
}

const CameraModel& SimulatedAerobot::camera(CameraId id) const {
  return id == CameraId::kNavigation ? nav_camera_ : science_camera_;
}

double SimulatedAerobot::TerrainElevationBelow() const {
  return terrain_->ElevationAt(truth_.position_enu_m.x(), truth_.position_enu_m.y());
}

std::optional<std::string> SimulatedAerobot::CheckTarget(const GeoPoint& p,
                                                         const char* what) const {
  if (!IsValidLatLon(p.lat_deg, p.lon_deg) || !std::isfinite(p.alt_m)) {
    return fmt::format("{}: position ({}, {}, {}) is not a valid latitude/longitude/altitude", what,
                       p.lat_deg, p.lon_deg, p.alt_m);
  }
  return std::nullopt;
}

CommandAck SimulatedAerobot::GoTo(const GoToCommand& command) {
  if (mode_ == GuidanceMode::kLanded) return {false, "go-to: landed, the mission is over"};
  if (auto bad = CheckTarget(command.target, "go-to")) return {false, *bad};
  if (!std::isfinite(command.airspeed_mps) || command.airspeed_mps < 0 ||
      command.airspeed_mps > profile_.max_airspeed_mps) {
    return {false, fmt::format("go-to: airspeed {} m/s outside [0, {}] m/s", command.airspeed_mps,
                               profile_.max_airspeed_mps)};
  }
  if (truth_.battery_depleted) return {false, "go-to: battery depleted, propulsion unavailable"};
  target_enu_m_ = frame_.ToEnu(command.target);
  commanded_airspeed_mps_ =
      command.airspeed_mps > 0 ? command.airspeed_mps : profile_.cruise_airspeed_mps;
  commanded_airspeed_mps_ = std::max(commanded_airspeed_mps_, profile_.min_airspeed_mps);
  if (command.target.alt_m != 0.0) {
    auto ack = ChangeAltitude({command.target.alt_m, 0.0});
    if (!ack.accepted) return ack;
  }
  mode_ = GuidanceMode::kGoTo;
  goto_arrived_ = false;
  return {true, ""};
}

CommandAck SimulatedAerobot::StationKeep(const StationKeepCommand& command) {
  if (mode_ == GuidanceMode::kLanded) return {false, "station-keep: landed, the mission is over"};
  if (auto bad = CheckTarget(command.center, "station-keep")) return {false, *bad};
  if (!std::isfinite(command.radius_m) || command.radius_m <= 0) {
    return {false, fmt::format("station-keep: radius {} m must be positive", command.radius_m)};
  }
  target_enu_m_ = frame_.ToEnu(command.center);
  target_radius_m_ = command.radius_m;
  mode_ = GuidanceMode::kStationKeep;
  return {true, ""};
}

CommandAck SimulatedAerobot::ChangeAltitude(const AltitudeCommand& command) {
  if (mode_ == GuidanceMode::kLanded)
    return {false, "altitude change: landed, the mission is over"};
  if (!std::isfinite(command.altitude_m)) return {false, "altitude change: altitude is not finite"};
  // Limits are above the ground under the vehicle now; the guidance keeps clear of rising ground.
  const GeoPoint here = frame_.ToGeo(truth_.position_enu_m);
  const double agl = truth_.height_agl_m + (command.altitude_m - here.alt_m);
  if (agl > profile_.ceiling_agl_m || agl < profile_.min_height_agl_m) {
    return {false, fmt::format("altitude change: {:.0f} m is {:.0f} m above the ground, outside "
                               "the flown envelope [{:.0f}, {:.0f}] m",
                               command.altitude_m, agl, profile_.min_height_agl_m,
                               profile_.ceiling_agl_m)};
  }
  if (!std::isfinite(command.climb_rate_mps) || command.climb_rate_mps < 0 ||
      command.climb_rate_mps > profile_.max_climb_rate_mps) {
    return {false, fmt::format("altitude change: climb rate {} m/s outside [0, {}] m/s",
                               command.climb_rate_mps, profile_.max_climb_rate_mps)};
  }
  // Commanded altitudes are geodetic; the dynamics work in ENU, whose z differs by the curvature
  // drop at this distance from the origin.
  target_altitude_m_ = truth_.position_enu_m.z() + (command.altitude_m - here.alt_m);
  climb_rate_limit_mps_ =
      command.climb_rate_mps > 0 ? command.climb_rate_mps : profile_.max_climb_rate_mps;
  return {true, ""};
}

CommandAck SimulatedAerobot::Hold() {
  if (mode_ == GuidanceMode::kLanded) return {false, "hold: landed, the mission is over"};
  mode_ = GuidanceMode::kHold;
  commanded_heading_deg_ = truth_.attitude.yaw_deg;
  commanded_airspeed_mps_ = truth_.airspeed_mps;
  target_altitude_m_ = truth_.position_enu_m.z();
  return {true, ""};
}

CommandAck SimulatedAerobot::Land() {
  if (mode_ == GuidanceMode::kLanded) return {false, "land: already landed"};
  mode_ = GuidanceMode::kLanded;
  return {true, ""};
}

void SimulatedAerobot::AdvanceTo(MissionTime t) {
  assert(t >= truth_.t - 1e-9);
  while (truth_.t < t - 1e-9) Step(std::min(options_.integration_step_s, t - truth_.t));
  SampleSensors();
}

void SimulatedAerobot::Step(double dt) {
  if (mode_ == GuidanceMode::kLanded) {
    // On the ground and powered down: nothing moves, nothing draws.
    truth_.airspeed_mps = 0;
    truth_.velocity_enu_mps.setZero();
    truth_.climb_rate_mps = 0;
    truth_.turn_rate_dps = 0;
    truth_.power_w = 0;
    truth_.t += dt;
    return;
  }
  const double v_max = profile_.max_airspeed_mps;
  const Eigen::Vector2d p = truth_.position_enu_m.head<2>();
  const double alpha = dt / (options_.wind_estimate_timescale_s + dt);
  wind_estimate_en_mps_ += alpha * (truth_.wind_enu_mps.head<2>() - wind_estimate_en_mps_);
  const Eigen::Vector2d w = wind_estimate_en_mps_;

  double desired_heading = commanded_heading_deg_;
  double desired_airspeed = commanded_airspeed_mps_;
  const Eigen::Vector2d to_target = target_enu_m_.head<2>() - p;
  if (mode_ == GuidanceMode::kGoTo) {
    // Arrived once over the point, or when passing it within the station-keeping radius (the
    // ground track is moving away again); then it keeps station there until told otherwise.
    const Eigen::Vector2d v_ground = truth_.velocity_enu_mps.head<2>();
    const bool over_point = to_target.norm() <= std::max(kOverPointM, v_ground.norm() * dt);
    const bool passing =
        to_target.norm() <= profile_.station_keep_radius_m && to_target.dot(v_ground) < 0.0;
    if (over_point || passing) {
      goto_arrived_ = true;
      mode_ = GuidanceMode::kStationKeep;
      target_radius_m_ = profile_.station_keep_radius_m;
    } else {
      // Crab into the crosswind so the ground track points at the target.
      const Eigen::Vector2d u = to_target.normalized();
      const Eigen::Vector2d w_perp = w - w.dot(u) * u;
      const double v = commanded_airspeed_mps_;
      Eigen::Vector2d air;
      if (w_perp.norm() < v) {
        air = -w_perp + std::sqrt(v * v - w_perp.squaredNorm()) * u;
      } else {
        air = -w_perp.normalized() * v;
      }
      desired_heading = HeadingDegOf(air);
    }
  }
  if (mode_ == GuidanceMode::kStationKeep) {
    // Ask for a ground velocity back toward the centre (gentle inside the radius), and fly the air
    // velocity that gives it in the current wind: into the wind when on station.
    const double d = to_target.norm();
    const double gain = options_.station_keep_gain_per_s * (d > target_radius_m_ ? 4.0 : 1.0);
    Eigen::Vector2d v_ground = to_target * gain;
    if (v_ground.norm() > profile_.cruise_airspeed_mps) {
      v_ground = v_ground.normalized() * profile_.cruise_airspeed_mps;
    }
    const Eigen::Vector2d air = v_ground - w;
    desired_airspeed = Clamp(air.norm(), profile_.min_airspeed_mps, v_max);
    if (air.norm() > 1e-3) desired_heading = HeadingDegOf(air);
  }
  if (truth_.battery_depleted) desired_airspeed = 0.0;

  // Turn-rate and acceleration limited response.
  const double heading_error = WrapDeg180(desired_heading - truth_.attitude.yaw_deg);
  const double turn_rate = Clamp(options_.heading_gain_per_s * heading_error,
                                 -profile_.max_turn_rate_dps, profile_.max_turn_rate_dps);
  truth_.attitude.yaw_deg = WrapDeg360(truth_.attitude.yaw_deg + turn_rate * dt);
  truth_.turn_rate_dps = turn_rate;
  const double dv = Clamp(desired_airspeed - truth_.airspeed_mps, -profile_.max_accel_mps2 * dt,
                          profile_.max_accel_mps2 * dt);
  truth_.airspeed_mps = Clamp(truth_.airspeed_mps + dv, 0.0, v_max);

  // Altitude: toward the target, but never below the flown minimum over the ground beneath.
  const double ground_z = TerrainElevationBelow();
  const double floor_z = ground_z + profile_.min_height_agl_m;
  const double goal_z = std::max(target_altitude_m_, floor_z);
  const double climb = Clamp((goal_z - truth_.position_enu_m.z()) / std::max(dt, 1.0),
                             -climb_rate_limit_mps_, climb_rate_limit_mps_);
  truth_.climb_rate_mps = climb;

  truth_.wind_enu_mps = wind_gain_ * wind_.Wind(truth_.position_enu_m, truth_.t);
  if (truth_.t < gust_until_s_) truth_.wind_enu_mps += gust_enu_mps_;
  const Eigen::Vector2d air = UnitVectorOfHeading(truth_.attitude.yaw_deg) * truth_.airspeed_mps;
  last_velocity_enu_mps_ = truth_.velocity_enu_mps;
  truth_.velocity_enu_mps << air + truth_.wind_enu_mps.head<2>(), climb + truth_.wind_enu_mps.z();
  truth_.position_enu_m += truth_.velocity_enu_mps * dt;
  truth_.distance_flown_m += truth_.velocity_enu_mps.head<2>().norm() * dt;
  truth_.t += dt;

  // Attitude: coordinated-turn bank, climb pitch, and gust wander (an OU process).
  const double phi = std::exp(-dt / kAttitudeDisturbanceTimescaleS);
  const double innov = kAttitudeDisturbanceSd * std::sqrt(1 - phi * phi);
  attitude_disturbance_deg_ =
      phi * attitude_disturbance_deg_ +
      Eigen::Vector2d(attitude_rng_.Normal(0, innov), attitude_rng_.Normal(0, innov));
  const double bank =
      RadToDeg(std::atan(truth_.airspeed_mps * DegToRad(turn_rate) / profile_.gravity_mps2));
  truth_.attitude.roll_deg = Clamp(bank, -kMaxRollDeg, kMaxRollDeg) + attitude_disturbance_deg_.y();
  truth_.attitude.pitch_deg = RadToDeg(std::atan2(climb, std::max(truth_.airspeed_mps, 1.0))) +
                              attitude_disturbance_deg_.x();
  truth_.height_agl_m = truth_.position_enu_m.z() - TerrainElevationBelow();

  // Energy.
  const double altitude_m = frame_.origin().alt_m + truth_.position_enu_m.z();  // for air density
  truth_.power_w = profile_.FlightPowerW(truth_.airspeed_mps, altitude_m, climb);
  truth_.energy_used_wh += truth_.power_w * dt / 3600.0;
  const double net_w = truth_.power_w - profile_.rtg_power_w;
  truth_.battery_soc =
      Clamp(truth_.battery_soc - net_w * dt / 3600.0 / profile_.battery_capacity_wh, 0.0, 1.0);
  if (truth_.battery_soc <= 0.0) truth_.battery_depleted = true;
}

void SimulatedAerobot::InjectGpsOutage(double duration_s) {
  gps_outage_until_s_ = std::max(gps_outage_until_s_, truth_.t + duration_s);
}

void SimulatedAerobot::InjectWindGain(double gain) {
  assert(std::isfinite(gain) && gain >= 0);
  wind_gain_ = gain;
}

void SimulatedAerobot::InjectGust(double speed_mps, double from_direction_deg, double duration_s) {
  assert(std::isfinite(speed_mps) && speed_mps >= 0 && std::isfinite(from_direction_deg));
  assert(duration_s >= 0);
  // Blowing FROM a direction moves the air toward the opposite heading (as WindField).
  gust_enu_mps_ << UnitVectorOfHeading(from_direction_deg + 180.0) * speed_mps, 0.0;
  gust_until_s_ = truth_.t + duration_s;
}

void SimulatedAerobot::InjectCameraFailure(CameraId camera, double duration_s) {
  assert(duration_s >= 0);  // infinity: for good
  const auto i = CameraIndex(camera);
  if (!CameraFailed(camera)) camera_failed_since_s_[i] = truth_.t;
  camera_failed_until_s_[i] = std::max(camera_failed_until_s_[i], truth_.t + duration_s);
}

bool SimulatedAerobot::CameraFailed(CameraId camera) const {
  return truth_.t < camera_failed_until_s_[CameraIndex(camera)];
}

void SimulatedAerobot::InjectBatteryLoss(double fraction_of_capacity) {
  truth_.battery_soc = Clamp(truth_.battery_soc - fraction_of_capacity, 0.0, 1.0);
}

void SimulatedAerobot::SampleSensors() {
  const SensorSpec& s = sensor_spec_;
  Rng& rng = sensor_rng_;
  const double dt = std::max(1e-6, truth_.t - last_sensor_t_);
  last_sensor_t_ = truth_.t;
  Telemetry tm;
  tm.t = truth_.t;
  tm.mode = mode_;
  tm.goto_arrived = goto_arrived_;
  tm.battery_soc = truth_.battery_soc;
  tm.energy_used_wh = truth_.energy_used_wh;
  tm.power_w = truth_.power_w;
  tm.sondes_remaining = sondes_remaining_;

  const Eigen::Matrix3d r_enu_body = RotationEnuFromBody(truth_.attitude);
  ImuReading imu;
  imu.gyro_body_radps = Eigen::Vector3d(
      rng.Normal(0, DegToRad(s.imu_gyro_noise_dps)), rng.Normal(0, DegToRad(s.imu_gyro_noise_dps)),
      DegToRad(-truth_.turn_rate_dps) + rng.Normal(0, DegToRad(s.imu_gyro_noise_dps)));
  const double step = std::max(options_.integration_step_s, 1e-3);
  const Eigen::Vector3d accel_enu = (truth_.velocity_enu_mps - last_velocity_enu_mps_) / step;
  const Eigen::Vector3d specific_force_enu =
      accel_enu + Eigen::Vector3d(0, 0, profile_.gravity_mps2);
  imu.specific_force_body_mps2 = r_enu_body.transpose() * specific_force_enu;
  for (int i = 0; i < 3; ++i)
    imu.specific_force_body_mps2[i] += rng.Normal(0, s.imu_accel_noise_mps2);
  tm.sensors.imu = imu;

  tm.sensors.compass_heading_deg =
      WrapDeg360(truth_.attitude.yaw_deg + rng.Normal(0, s.compass_noise_deg));
  tm.sensors.inclinometer_pitch_deg = truth_.attitude.pitch_deg + rng.Normal(0, 0.3);
  tm.sensors.inclinometer_roll_deg = truth_.attitude.roll_deg + rng.Normal(0, 0.3);

  const GeoPoint true_geo = frame_.ToGeo(truth_.position_enu_m);
  // The barometer drifts slowly with the weather; a random walk of a few metres an hour.
  baro_bias_m_ += rng.Normal(0, 0.02 * std::sqrt(dt));
  tm.sensors.baro_altitude_m = true_geo.alt_m + baro_bias_m_ + rng.Normal(0, s.baro_noise_m);
  if (truth_.height_agl_m <= profile_.laser_altimeter_max_range_m) {
    tm.sensors.laser_height_agl_m = truth_.height_agl_m + rng.Normal(0, s.laser_noise_m);
  }

  // GPS: outages start at a Poisson rate and last an exponential time; while up, a slowly
  // wandering bias plus white noise.
  if (truth_.t >= gps_outage_until_s_ && s.gps_dropout_rate_per_s > 0 &&
      rng.Bernoulli(1.0 - std::exp(-s.gps_dropout_rate_per_s * dt))) {
    gps_outage_until_s_ = truth_.t - std::log(1.0 - rng.Uniform(0, 0.999)) * s.gps_mean_dropout_s;
  }
  const double phi = std::exp(-dt / kGpsBiasTimescaleS);
  const double innov = s.gps_noise_m * 0.7 * std::sqrt(1 - phi * phi);
  gps_bias_en_m_ =
      phi * gps_bias_en_m_ + Eigen::Vector2d(rng.Normal(0, innov), rng.Normal(0, innov));
  if (truth_.t >= gps_outage_until_s_) {
    GpsFix fix;
    const Eigen::Vector3d measured =
        truth_.position_enu_m +
        Eigen::Vector3d(gps_bias_en_m_.x() + rng.Normal(0, 0.7 * s.gps_noise_m),
                        gps_bias_en_m_.y() + rng.Normal(0, 0.7 * s.gps_noise_m),
                        rng.Normal(0, 1.5 * s.gps_noise_m));
    fix.position = frame_.ToGeo(measured);
    fix.velocity_enu_mps =
        truth_.velocity_enu_mps +
        Eigen::Vector3d(rng.Normal(0, 0.1), rng.Normal(0, 0.1), rng.Normal(0, 0.2));
    fix.horizontal_sigma_m = s.gps_noise_m;
    tm.sensors.gps = fix;
  }

  // Relative wind at the gondola: air velocity minus the vehicle's velocity through the air.
  const Eigen::Vector3d air_rel_enu =
      truth_.wind_enu_mps - truth_.velocity_enu_mps;  // air moving past the vehicle
  const Eigen::Vector3d air_rel_body = r_enu_body.transpose() * air_rel_enu;
  AnemometerReading anemo;
  anemo.airspeed_mps =
      std::max(0.0, air_rel_body.head<2>().norm() + rng.Normal(0, s.anemometer_noise_mps));
  // Air arriving from the right flows toward +y (left) in body FLU.
  anemo.angle_of_sideslip_deg =
      RadToDeg(std::atan2(air_rel_body.y(), -air_rel_body.x())) + rng.Normal(0, 1.0);
  tm.sensors.anemometer = anemo;
  telemetry_ = tm;
}

Telemetry SimulatedAerobot::GetTelemetry() const { return telemetry_; }

Result<SondeDescent> SimulatedAerobot::ReleaseSonde() {
  if (sondes_remaining_ <= 0) {
    return Fail(fmt::format("sonde release: none left ({} carried by {})", profile_.sonde_count,
                            profile_.name));
  }
  assert(profile_.sonde_descent_rate_mps > 0);  // a profile that carries sondes says how they fall
  --sondes_remaining_;
  telemetry_.sondes_remaining = sondes_remaining_;
  SondeDescent d;
  d.released_at_s = truth_.t;
  d.release_position = frame_.ToGeo(truth_.position_enu_m);
  // It drifts with the wind at each height it passes, so it lands downwind of the release point.
  constexpr double kStepS = 5.0;
  constexpr int kSampleEverySteps = 6;
  Eigen::Vector3d p = truth_.position_enu_m;
  double since_s = 0;
  for (int step = 0;; ++step) {
    const Eigen::Vector2d wind = wind_.Wind(p, truth_.t + since_s).head<2>();
    if (step % kSampleEverySteps == 0) {
      const double alt_m = frame_.ToGeo(p).alt_m;
      d.profile.push_back({since_s, alt_m, wind, profile_.AirDensityKgpm3(alt_m)});
    }
    const double ground_z = terrain_->ElevationAt(p.x(), p.y());
    const double fall_m = std::min(profile_.sonde_descent_rate_mps * kStepS, p.z() - ground_z);
    if (fall_m <= 0) break;
    const double dt = fall_m / profile_.sonde_descent_rate_mps;
    p.head<2>() += wind * dt;
    p.z() -= fall_m;
    since_s += dt;
  }
  d.descent_s = since_s;
  d.landing_position = frame_.ToGeo(p);
  d.surface_elevation_m = d.landing_position.alt_m;
  return d;
}

Result<CapturedImage> SimulatedAerobot::Capture(CameraId camera_id) {
  if (CameraFailed(camera_id)) {
    const auto i = CameraIndex(camera_id);
    return Fail(fmt::format("{} camera: no frame: failed at t={:.1f} s{}", CameraIdName(camera_id),
                            camera_failed_since_s_[i],
                            std::isinf(camera_failed_until_s_[i])
                                ? " (for good)"
                                : fmt::format(" until t={:.1f} s", camera_failed_until_s_[i])));
  }
  const CameraModel& cam = camera(camera_id);
  const Pose pose{truth_.position_enu_m, truth_.attitude};
  CapturedImage out;
  out.image = renderer_.Render(cam, pose, &camera_rng_);
  ImageMetadata& m = out.metadata;
  m.camera = camera_id;
  m.t = truth_.t;
  m.intrinsics = cam.intrinsics;
  m.rotation_body_from_camera = cam.rotation_body_from_camera;
  const Telemetry& tm = telemetry_;
  if (tm.sensors.gps) m.gps_position = tm.sensors.gps->position;
  m.height_agl_m = tm.sensors.laser_height_agl_m;
  m.attitude = Attitude{tm.sensors.compass_heading_deg.value_or(0.0),
                        tm.sensors.inclinometer_pitch_deg.value_or(0.0),
                        tm.sensors.inclinometer_roll_deg.value_or(0.0)};
  truth_.energy_used_wh += profile_.CaptureEnergyWh();
  truth_.battery_soc = Clamp(
      truth_.battery_soc - profile_.CaptureEnergyWh() / profile_.battery_capacity_wh, 0.0, 1.0);
  return out;
}

}  // namespace aeroasis
