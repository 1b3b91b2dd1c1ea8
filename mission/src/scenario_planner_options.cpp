#include "aeroasis/mission/scenario_planner_options.hpp"

namespace aeroasis {

PlannerOptions PlannerOptionsForScenario(const Scenario& scenario) {
  const MissionSpec& spec = scenario.mission;
  PlannerOptions o;
  o.mission_end_s = scenario.duration_s;
  if (spec.return_home) o.home = spec.home;
  o.home_tolerance_m = spec.home_tolerance_m;
  o.forecast_wind_speed_mps = scenario.wind.mean_speed_mps;  // the forecast
  o.forecast_wind_stddev_mps = scenario.wind.SpeedStddevMps();
  o.land_on_reserve = spec.land_on_reserve;
  // Navigation frames, and science frames once they begin, are taken whatever the plan.
  o.routine_capture_rate_hz =
      1.0 / scenario.nav_frame_interval_s + (spec.signatures.empty() || spec.science_interval_s <= 0
                                                 ? 0.0
                                                 : 1.0 / spec.science_interval_s);
  o.altitude_m = scenario.start_altitude_m;
  o.energy_reserve_fraction = spec.energy_reserve_fraction;
  o.airspeed_mps = spec.airspeed_mps;
  o.storage_capacity_bytes = spec.storage_capacity_bytes;
  o.survey_descent_m = spec.survey_descent_m;
  o.downlink_windows = spec.downlink;
  o.seed = scenario.seed;
  // A budget the iterations always reach first.
  o.time_budget_s = 30;
  return o;
}

}  // namespace aeroasis
