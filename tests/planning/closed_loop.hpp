#pragma once
// The planner and the executive flying the simulated aerobot of a scenario, without cameras or
// onboard science (the executive's navigator from GPS, compass and anemometer): fast enough to
// fly whole missions of many seeds in a test, so the planner's energy projections, the reserve,
// the end of the mission and the plan's stability are checked against the simulated truth.
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/exec/executive.hpp"
#include "aeroasis/mission/scenario.hpp"
#include "aeroasis/mission/scenario_planner_options.hpp"
#include "aeroasis/planning/continuous_planner.hpp"
#include "aeroasis/sim/simulated_aerobot.hpp"
#include "aeroasis/sim/terrain.hpp"

namespace aeroasis::testing {

struct ClosedLoopFaults {
  double battery_loss_at_s = -1;  // < 0: none
  double battery_loss_fraction = 0;
  double gps_outage_at_s = -1;
  double gps_outage_s = 0;
  double wind_gain_at_s = -1;  // the wind blows this many times harder from then on
  double wind_gain = 1;
  // Goals raised during the flight (as onboard science raises them), each given to the planner
  // at its received_at_s.
  std::vector<ObservationGoal> goals_during_flight;
};

struct ClosedLoopRun {
  // The last plan that changed (the one then flown to the end), made after `projection_at_s`:
  // when it was made and the battery energy it projects at mission end.
  double projection_made_s = -1;
  double projected_end_wh = 0;
  double energy_at_projection_wh = 0;
  double true_end_wh = 0;  // the simulator's battery at mission end
  double min_soc = 1;
  bool reserve_crossed_outside_safe_mode = false;
  bool safe_mode = false;
  double end_distance_from_home_m = 0;
  int executed = 0;
  PlannerMetrics metrics;
  std::string log;  // every planner output, one line each: for same-seed comparisons
};

inline ClosedLoopRun FlyClosedLoop(Scenario s, ClosedLoopFaults faults = {},
                                   double projection_at_s = 0,
                                   const std::function<void(PlannerOptions&)>& tune = nullptr) {
  ClosedLoopRun run;
  const LocalFrame frame(s.origin, s.body);
  s.terrain.resolution_m = std::max(s.terrain.resolution_m, 20.0);  // only its height is used
  s.science_camera = {64, 48, 75.0, 1, 0.0};
  auto terrain = MakeTerrain(s.terrain, frame, s.source);
  if (!terrain) {
    run.log = terrain.error().message;
    return run;
  }
  auto made = SimulatedAerobot::FromScenario(s, std::make_shared<const Terrain>(*terrain));
  if (!made) {
    run.log = made.error().message;
    return run;
  }
  SimulatedAerobot& vehicle = **made;
  const MissionSpec& spec = s.mission;
  PlannerOptions o = PlannerOptionsForScenario(s);
  // No cameras fly here: no routine frames to pay for and no products to downlink.
  o.routine_capture_rate_hz = 0;
  o.downlink_windows.clear();
  if (tune) tune(o);
  ContinuousPlanner planner(vehicle.profile(), frame, o);
  auto goals = ParseGoalFile(spec.goals_yaml, s.source);
  if (!goals) {
    run.log = goals.error().message;
    return run;
  }
  for (const ObservationGoal& g : *goals) (void)planner.AddGoal(g, 0);

  Executive exec({}, [](const CommittedActivity&, const CapturedImage&) {});
  TelemetryNavigator nav(frame);
  std::optional<GeoPoint> end_point;
  std::ostringstream log;
  const double dt = 1.0 / exec.options().tick_rate_hz;
  const auto ticks = static_cast<long>(std::ceil(s.duration_s / dt));
  const long ticks_per_plan = std::max(1L, std::lround(spec.planner_interval_s / dt));
  const double capacity_wh = vehicle.profile().battery_capacity_wh;
  bool replan = true, loss_below = false, in_safe_mode = false;
  for (long k = 0; k <= ticks; ++k) {
    const MissionTime t = k * dt;
    vehicle.AdvanceTo(t);
    if (vehicle.GetTelemetry().mode == GuidanceMode::kLanded) break;  // the mission is over
    if (faults.battery_loss_at_s >= 0 && t >= faults.battery_loss_at_s) {
      vehicle.InjectBatteryLoss(faults.battery_loss_fraction);
      loss_below = vehicle.truth().battery_soc < spec.energy_reserve_fraction;
      replan = true;
      faults.battery_loss_at_s = -1;  // once
    }
    if (faults.gps_outage_at_s >= 0 && t >= faults.gps_outage_at_s &&
        t < faults.gps_outage_at_s + dt) {
      vehicle.InjectGpsOutage(faults.gps_outage_s);
    }
    if (faults.wind_gain_at_s >= 0 && t >= faults.wind_gain_at_s &&
        t < faults.wind_gain_at_s + dt) {
      vehicle.InjectWindGain(faults.wind_gain);
    }
    for (ObservationGoal& g : faults.goals_during_flight) {
      if (g.id.empty() || t < g.received_at_s) continue;
      (void)planner.AddGoal(g, t);
      g.id.clear();  // given
      replan = true;
    }
    const double soc = vehicle.truth().battery_soc;
    run.min_soc = std::min(run.min_soc, soc);
    if (soc < spec.energy_reserve_fraction - 1e-9 && !in_safe_mode && !loss_below) {
      run.reserve_crossed_outside_safe_mode = true;
    }
    if (auto e = nav.Update(vehicle.GetTelemetry())) exec.Tick(t, vehicle, *e);
    for (const ExecutiveMessage& m : exec.TakeMessages()) {
      if (const auto* st = std::get_if<ActivityStatus>(&m)) {
        if (st->state != ActivityState::kStarted) replan = true;
      }
      planner.ProcessMessage(m);
    }
    if (!(replan || k % ticks_per_plan == 0)) continue;
    replan = false;
    const PlannerOutput out = planner.Step(t);
    if (std::getenv("AEROASIS_CLOSED_LOOP_TRACE")) {
      log << "t=" << t << " soc " << soc << " end_wh " << planner.plan().end_energy_wh
          << " power_w " << vehicle.truth().power_w << " airspeed " << vehicle.truth().airspeed_mps
          << " wind " << vehicle.truth().wind_enu_mps.head<2>().norm() << "\n";
    }
    if (out.safe_mode) {
      exec.AbortAll(t, "aborted: safe mode");
      log << "t=" << t << " safe_mode " << out.safe_mode->activity << "\n";
      in_safe_mode = true;
    }
    if (out.safe_mode_exit) {
      log << "t=" << t << " safe_mode_exited " << out.safe_mode_exit->reason << "\n";
      in_safe_mode = false;
    }
    for (const ObservationTransition& tr : out.transitions) {
      log << "t=" << tr.t << " " << tr.goal_id << " " << ObservationStateName(tr.from) << "->"
          << ObservationStateName(tr.to) << " " << tr.reason << "\n";
    }
    if (std::getenv("AEROASIS_CLOSED_LOOP_TRACE")) {
      for (const auto& e : out.eta_revisions)
        log << "t=" << t << " eta " << e.goal_id << " " << e.new_eta_s << "\n";
    }
    for (const Unscheduled& u : out.unscheduled) {
      log << "t=" << t << " not_scheduled " << u.goal_id << " " << u.reason << "\n";
    }
    for (const RescindRequest& r : out.rescinds) planner.ProcessMessage(exec.Rescind(r, t));
    for (const AbortRequest& a : out.aborts) {
      log << "t=" << t << " abort " << a.id << " " << a.reason << "\n";
      (void)exec.Abort(a, t);
    }
    for (const CommittedActivity& a : out.commits) {
      if (a.id == ContinuousPlanner::kEndActivityId) end_point = a.target;
      log << "t=" << t << " commit " << a.id << "\n";
      exec.Commit(a);
    }
    if (t >= projection_at_s && (run.projection_made_s < 0 || out.plan_changed)) {
      run.projection_made_s = t;
      run.projected_end_wh = planner.plan().end_energy_wh;
      run.energy_at_projection_wh = soc * capacity_wh;
    }
  }
  run.true_end_wh = vehicle.truth().battery_soc * capacity_wh;
  run.metrics = planner.metrics();
  run.safe_mode = run.metrics.safe_mode;
  const GeoPoint end_at = spec.return_home ? spec.home : end_point.value_or(spec.home);
  run.end_distance_from_home_m =
      (vehicle.truth().position_enu_m - frame.ToEnu(end_at)).head<2>().norm();
  for (const ObservationGoal& g : planner.goals()) {
    run.executed += planner.StateOf(g.id) == ObservationState::kExecuted ? 1 : 0;
  }
  run.log = log.str();
  return run;
}

}  // namespace aeroasis::testing
