#pragma once
#include <Eigen/Core>
#include <optional>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/pose.hpp"

namespace aeroasis {

struct ImuReading {
  Eigen::Vector3d gyro_body_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d specific_force_body_mps2 = Eigen::Vector3d::Zero();  // accelerometer, FLU
};

struct GpsFix {
  GeoPoint position;
  Eigen::Vector3d velocity_enu_mps = Eigen::Vector3d::Zero();
  double horizontal_sigma_m = 0;
};

// The relative wind measured by the ultrasonic anemometer: the air's motion seen from the gondola.
struct AnemometerReading {
  double airspeed_mps = 0;
  double angle_of_sideslip_deg = 0;  // positive when the air arrives from the right
};

// Raw sensor readings at one instant. A reading that is absent did not arrive (outage, fault, or a
// recording that lacks it); consumers must not assume any of them.
struct SensorReadings {
  std::optional<ImuReading> imu;
  std::optional<double> compass_heading_deg;
  std::optional<double> inclinometer_pitch_deg;
  std::optional<double> inclinometer_roll_deg;
  std::optional<double> baro_altitude_m;
  std::optional<double> laser_height_agl_m;
  std::optional<GpsFix> gps;
  std::optional<AnemometerReading> anemometer;
};

enum class GuidanceMode {
  kIdle,         // no command yet (or replay: not commandable)
  kGoTo,         // flying to a point
  kStationKeep,  // holding within a radius of a point
  kHold,         // holding the current heading, airspeed and altitude
  kLanded,       // on the ground, powered down: the mission is over
};
const char* GuidanceModeName(GuidanceMode mode);

struct Telemetry {
  MissionTime t = 0;
  SensorReadings sensors;
  GuidanceMode mode = GuidanceMode::kIdle;
  bool goto_arrived = false;  // the vehicle's own guidance reached its go-to point
  double battery_soc = 1.0;   // state of charge, 0..1
  double energy_used_wh = 0;  // drawn from all sources since mission start
  double power_w = 0;         // current electrical load
  int sondes_remaining = 0;
};

}  // namespace aeroasis
