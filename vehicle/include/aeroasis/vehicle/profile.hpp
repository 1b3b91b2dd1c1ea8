#pragma once
#include <string>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

// The power and energy model of an aerobot: every load, declared once with its unit and range
// (Parameters(), profile.cpp), integrated by the simulator and projected by the planner through
// the same VehicleProfile functions, so a plan's energy timeline and the flown battery agree.
struct PowerModel {
  // Propulsion = 0.5 rho v^3 drag_area / efficiency: steeply rising with airspeed.
  double drag_area_m2 = 0;
  double propulsive_efficiency = 0.5;
  double climb_power_w_per_mps = 0;
  double avionics_power_w = 0;
  double payload_power_w = 0;
  double capture_energy_j = 0;
  // Holding station in gusty wind flies faster than the mean wind: the gusts, and the return to
  // the centre after each one. The hold's airspeed is the mean wind speed plus this.
  double hold_airspeed_margin_mps = 0;

  static const ParameterTable<PowerModel>& Parameters();
  // The first field out of range, named "{source}: power.{field}".
  Status Validate(const std::string& source) const;
};

// Everything that distinguishes one aerobot from another: size, performance limits, the power
// model's coefficients and the energy sources. Declared once here with units in the names.
struct VehicleProfile {
  std::string name;
  double length_m = 0;
  double volume_m3 = 0;
  double gravity_mps2 = 9.80665;
  double surface_air_density_kgpm3 = 1.225;  // at the body's reference surface (alt 0)
  double density_scale_height_m = 8500;

  double cruise_airspeed_mps = 0;
  double min_airspeed_mps = 0;  // below this the fins give no steering authority
  double max_airspeed_mps = 0;
  double max_turn_rate_dps = 0;
  double max_accel_mps2 = 0;
  double max_climb_rate_mps = 0;
  double ceiling_agl_m = 0;          // highest it is flown above the ground
  double min_height_agl_m = 0;       // lowest it is flown above the ground
  double station_keep_radius_m = 0;  // where go-to leaves it on arrival

  PowerModel power;

  double battery_capacity_wh = 0;
  double rtg_power_w = 0;  // radioisotope power (0 for the field aerobot); surplus charges
  double laser_altimeter_max_range_m = 0;
  int sonde_count = 0;                // carried at launch
  double sonde_descent_rate_mps = 0;  // under its parachute

  static VehicleProfile JplFieldAerobot();
  static VehicleProfile TitanAerobot();
  // "jpl-field-aerobot" or "titan-aerobot".
  static Result<VehicleProfile> Named(const std::string& name);

  double AirDensityKgpm3(double altitude_m) const;
  // Checks every field (the power model's included); errors name the profile and the field.
  Status Validate() const;

  // The power model's loads, in watts. The simulator integrates FlightPowerW; the planner projects
  // CruisePowerW on traverses, HoldPowerW while holding station, ClimbPowerW on altitude changes.
  double PropulsionPowerW(double airspeed_mps, double altitude_m) const;
  // Total electrical load in steady flight at this airspeed and climb rate.
  double FlightPowerW(double airspeed_mps, double altitude_m, double climb_rate_mps) const;
  double CruisePowerW(double airspeed_mps, double altitude_m) const;
  // Station-keeping against a mean wind of this speed (the hold margin added, within the
  // airspeed limits).
  double HoldAirspeedMps(double wind_speed_mps) const;
  double HoldPowerW(double wind_speed_mps, double altitude_m) const;
  double ClimbPowerW(double climb_rate_mps) const;
  double CaptureEnergyWh() const { return power.capture_energy_j / 3600.0; }
};

}  // namespace aeroasis
