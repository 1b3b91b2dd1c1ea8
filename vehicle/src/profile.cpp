#include "aeroasis/vehicle/profile.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace aeroasis {

VehicleProfile VehicleProfile::JplFieldAerobot() {
  // The JPL aerobot of the 2008 field trials: 11 m long, 2.5 m diameter, 34 m^3, 13 m/s top speed,
  // flown below 1000 m, about 60 minutes of battery at cruise.
  VehicleProfile p;
  p.name = "jpl-field-aerobot";
  p.length_m = 11.0;
  p.volume_m3 = 34.0;
  p.gravity_mps2 = 9.80665;
  p.surface_air_density_kgpm3 = 1.225;
  p.density_scale_height_m = 8500.0;
  p.cruise_airspeed_mps = 8.0;
  p.min_airspeed_mps = 1.0;
  p.max_airspeed_mps = 13.0;
  p.max_turn_rate_dps = 12.0;
  p.max_accel_mps2 = 0.6;
  p.max_climb_rate_mps = 2.0;
  p.ceiling_agl_m = 1000.0;
  p.min_height_agl_m = 30.0;
  p.station_keep_radius_m = 25.0;
  p.power.drag_area_m2 = 0.032 * std::pow(34.0, 2.0 / 3.0);  // ~0.34 m^2
  p.power.propulsive_efficiency = 0.55;
  p.power.climb_power_w_per_mps = 15.0;
  p.power.avionics_power_w = 35.0;
  p.power.payload_power_w = 10.0;
  p.power.capture_energy_j = 5.0;
  p.power.hold_airspeed_margin_mps = 0.05;  // fly holds, measured: bench/RESULTS.md
  p.battery_capacity_wh = 215.0;            // ~60 min at 8 m/s (about 210 W all told at 1.25 km)
  p.rtg_power_w = 0.0;
  p.laser_altimeter_max_range_m = 1500.0;
  return p;
}

VehicleProfile VehicleProfile::TitanAerobot() {
  // A Titan aerobot in the manner of the JPL concept studies: a larger airship in an atmosphere
  // four times denser than Earth's at a seventh of the gravity, flown slowly on a
  // radioisotope power source with a battery for peaks.
  VehicleProfile p;
  p.name = "titan-aerobot";
  p.length_m = 14.0;
  p.volume_m3 = 200.0;
  p.gravity_mps2 = 1.352;
  p.surface_air_density_kgpm3 = 5.43;
  p.density_scale_height_m = 18000.0;
  p.cruise_airspeed_mps = 1.5;
  p.min_airspeed_mps = 0.2;
  p.max_airspeed_mps = 3.0;
  p.max_turn_rate_dps = 3.0;
  p.max_accel_mps2 = 0.05;
  p.max_climb_rate_mps = 1.0;
  p.ceiling_agl_m = 10000.0;
  p.min_height_agl_m = 300.0;
  p.station_keep_radius_m = 150.0;
  p.power.drag_area_m2 = 0.03 * std::pow(200.0, 2.0 / 3.0);  // ~1.0 m^2
  p.power.propulsive_efficiency = 0.55;
  p.power.climb_power_w_per_mps = 10.0;
  p.power.avionics_power_w = 50.0;
  p.power.payload_power_w = 20.0;
  p.power.capture_energy_j = 20.0;
  p.power.hold_airspeed_margin_mps =
      0.1;  // an allowance: Titan's holds draw less than the RTG gives
  p.battery_capacity_wh = 1500.0;
  p.rtg_power_w = 100.0;                    // an MMRTG-class source, electrical
  p.laser_altimeter_max_range_m = 12000.0;  // a radar altimeter at Titan
  // Small dropsondes for the sites onboard analysis finds; a few m/s under a parachute in the
  // dense air (Huygens came down at about 5 m/s near the surface).
  p.sonde_count = 3;
  p.sonde_descent_rate_mps = 4.0;
  return p;
}

Result<VehicleProfile> VehicleProfile::Named(const std::string& name) {
  if (name == "jpl-field-aerobot") return JplFieldAerobot();
  if (name == "titan-aerobot") return TitanAerobot();
  return Fail(fmt::format(
      "vehicle profile '{}': unknown (expected 'jpl-field-aerobot' or 'titan-aerobot')", name));
}

const ParameterTable<PowerModel>& PowerModel::Parameters() {
  static const ParameterTable<PowerModel> table({
      {"drag_area_m2", &PowerModel::drag_area_m2, ParameterRange::Closed(0.01, 100), "m^2",
       "drag coefficient times volume^(2/3)"},
      {"propulsive_efficiency", &PowerModel::propulsive_efficiency,
       ParameterRange::OpenClosed(0, 1), "", "shaft and propeller"},
      {"climb_power_w_per_mps", &PowerModel::climb_power_w_per_mps, ParameterRange::Closed(0, 1000),
       "W per m/s", "of climb or descent"},
      {"avionics_power_w", &PowerModel::avionics_power_w, ParameterRange::Closed(0, 5000), "W",
       "computer, radio, sensors; always on"},
      {"payload_power_w", &PowerModel::payload_power_w, ParameterRange::Closed(0, 5000), "W",
       "science instruments, on while flying"},
      {"capture_energy_j", &PowerModel::capture_energy_j, ParameterRange::Closed(0, 10000), "J",
       "one camera exposure and readout"},
      {"hold_airspeed_margin_mps", &PowerModel::hold_airspeed_margin_mps,
       ParameterRange::Closed(0, 10), "m/s", "a hold flies the mean wind speed plus this"},
  });
  return table;
}

Status PowerModel::Validate(const std::string& source) const {
  return Parameters().Validate(*this, source + ": power");
}

Status VehicleProfile::Validate() const {
  const std::string source = fmt::format("vehicle profile '{}'", name);
  if (!(battery_capacity_wh > 0 && std::isfinite(battery_capacity_wh))) {
    return Fail(fmt::format("{}: battery_capacity_wh: expected > 0 Wh, got {}", source,
                            battery_capacity_wh));
  }
  if (!(rtg_power_w >= 0 && std::isfinite(rtg_power_w))) {
    return Fail(fmt::format("{}: rtg_power_w: expected >= 0 W, got {}", source, rtg_power_w));
  }
  if (!(min_airspeed_mps >= 0 && min_airspeed_mps <= cruise_airspeed_mps &&
        cruise_airspeed_mps <= max_airspeed_mps)) {
    return Fail(
        fmt::format("{}: airspeeds: expected 0 <= min_airspeed_mps <= cruise_airspeed_mps <= "
                    "max_airspeed_mps, got {}, {}, {} m/s",
                    source, min_airspeed_mps, cruise_airspeed_mps, max_airspeed_mps));
  }
  return power.Validate(source);
}

double VehicleProfile::AirDensityKgpm3(double altitude_m) const {
  return surface_air_density_kgpm3 * std::exp(-altitude_m / density_scale_height_m);
}

double VehicleProfile::PropulsionPowerW(double airspeed_mps, double altitude_m) const {
  const double v = std::max(0.0, airspeed_mps);
  return 0.5 * AirDensityKgpm3(altitude_m) * v * v * v * power.drag_area_m2 /
         power.propulsive_efficiency;
}

double VehicleProfile::ClimbPowerW(double climb_rate_mps) const {
  return power.climb_power_w_per_mps * std::abs(climb_rate_mps);
}

double VehicleProfile::FlightPowerW(double airspeed_mps, double altitude_m,
                                    double climb_rate_mps) const {
  return PropulsionPowerW(airspeed_mps, altitude_m) + power.avionics_power_w +
         power.payload_power_w + ClimbPowerW(climb_rate_mps);
}

double VehicleProfile::CruisePowerW(double airspeed_mps, double altitude_m) const {
  return FlightPowerW(airspeed_mps, altitude_m, 0.0);
}

double VehicleProfile::HoldAirspeedMps(double wind_speed_mps) const {
  return std::clamp(std::abs(wind_speed_mps) + power.hold_airspeed_margin_mps, min_airspeed_mps,
                    max_airspeed_mps);
}

double VehicleProfile::HoldPowerW(double wind_speed_mps, double altitude_m) const {
  return FlightPowerW(HoldAirspeedMps(wind_speed_mps), altitude_m, 0.0);
}

}  // namespace aeroasis
