#include "aeroasis/vehicle/profile.hpp"

#include <fmt/format.h>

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
  p.drag_area_m2 = 0.032 * std::pow(34.0, 2.0 / 3.0);  // ~0.34 m^2
  p.propulsive_efficiency = 0.55;
  p.climb_power_w_per_mps = 15.0;
  p.hotel_power_w = 35.0;
  p.payload_power_w = 10.0;
  p.capture_energy_j = 5.0;
  p.battery_capacity_wh = 215.0;  // ~60 min at 8 m/s (about 210 W all told at 1.25 km)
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
  p.drag_area_m2 = 0.03 * std::pow(200.0, 2.0 / 3.0);  // ~1.0 m^2
  p.propulsive_efficiency = 0.55;
  p.climb_power_w_per_mps = 10.0;
  p.hotel_power_w = 50.0;
  p.payload_power_w = 20.0;
  p.capture_energy_j = 20.0;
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

double VehicleProfile::AirDensityKgpm3(double altitude_m) const {
  return surface_air_density_kgpm3 * std::exp(-altitude_m / density_scale_height_m);
}

double VehicleProfile::PropulsionPowerW(double airspeed_mps, double altitude_m) const {
  const double v = std::max(0.0, airspeed_mps);
  return 0.5 * AirDensityKgpm3(altitude_m) * v * v * v * drag_area_m2 / propulsive_efficiency;
}

double VehicleProfile::FlightPowerW(double airspeed_mps, double altitude_m,
                                    double climb_rate_mps) const {
  return PropulsionPowerW(airspeed_mps, altitude_m) + hotel_power_w + payload_power_w +
         climb_power_w_per_mps * std::abs(climb_rate_mps);
}

}  // namespace aeroasis
