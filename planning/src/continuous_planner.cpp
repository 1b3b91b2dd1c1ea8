#include "aeroasis/planning/continuous_planner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <tuple>
#include <utility>

#include "aeroasis/planning/route_optimizer.hpp"
#include "aeroasis/planning/traverse_model.hpp"

namespace aeroasis {

const char* ObservationStateName(ObservationState state) {
  switch (state) {
    case ObservationState::kRequested:
      return "requested";
    case ObservationState::kPending:
      return "pending";
    case ObservationState::kCommitted:
      return "committed";
    case ObservationState::kExecuted:
      return "executed";
    case ObservationState::kFailed:
      return "failed";
    case ObservationState::kWithdrawn:
      return "withdrawn";
  }
  return "unknown";
}

const char* EndOfMissionName(EndOfMission end) {
  switch (end) {
    case EndOfMission::kReturnHome:
      return "return-home";
    case EndOfMission::kHold:
      return "end-of-mission hold";
  }
  return "unknown";
}

const ParameterTable<PlannerOptions>& PlannerOptions::Parameters() {
  using R = ParameterRange;
  using P = PlannerOptions;
  static const ParameterTable<PlannerOptions> table({
      {"mission_end_s", &P::mission_end_s, R::Above(0), "s",
       "every activity done, and the vehicle home, by then"},
      {"home_tolerance_m", &P::home_tolerance_m, R::OpenClosed(0, 1e5), "m",
       "the return home ends this close"},
      {"airspeed_mps", &P::airspeed_mps, R::AtLeast(0), "m/s",
       "commanded on traverses; 0: the profile's cruise"},
      {"altitude_m", &P::altitude_m, R::Finite(), "m", "for air density and the power model"},
      {"energy_reserve_fraction", &P::energy_reserve_fraction, R::ClosedOpen(0, 1), "",
       "of battery capacity; never crossed"},
      {"energy_margin_fraction", &P::energy_margin_fraction, R::Closed(0, 1), "",
       "share of the baseline (holding to the end) also kept above the reserve"},
      {"add_margin_energy_fraction", &P::add_margin_energy_fraction, R::Closed(0, 1), "",
       "energy slack, of the battery capacity, a goal needs to enter the plan"},
      {"add_margin_s", &P::add_margin_s, R::Closed(0, 3600), "s",
       "time slack a goal needs to enter the plan"},
      {"add_margin_time_fraction", &P::add_margin_time_fraction, R::Closed(0, 1), "",
       "and at least this share of the time left"},
      {"swap_margin_fraction", &P::swap_margin_fraction, R::Closed(0, 10), "",
       "a plan dropping a goal that still fits must be worth this much more"},
      {"wind_smoothing_s", &P::wind_smoothing_s, R::Closed(0, 3600), "s",
       "the wind estimate is averaged over this long for planning"},
      {"wind_uncertainty_fraction", &P::wind_uncertainty_fraction, R::ClosedOpen(0, 1), "",
       "energy is budgeted for winds this much off the estimate"},
      {"forecast_wind_speed_mps", &P::forecast_wind_speed_mps, R::Closed(0, 100), "m/s",
       "the uplinked forecast's mean wind for costing holds; 0: none"},
      {"forecast_wind_stddev_mps", &P::forecast_wind_stddev_mps, R::Closed(0, 50), "m/s",
       "the forecast's spread of wind speed about its mean (gusts, spatial variation)"},
      {"forecast_weight_s", &P::forecast_weight_s, R::Closed(0, 1e5), "s",
       "the forecast counts as this long of estimates"},
      {"wind_sample_interval_s", &P::wind_sample_interval_s, R::OpenClosed(0, 3600), "s",
       "one wind estimate each (the executive's state reports)"},
      {"safe_mode_confirm_s", &P::safe_mode_confirm_s, R::Closed(0, 600), "s",
       "safe mode once the reserve has been out of reach this long (and left once regained as "
       "long)"},
      {"safe_mode_exit_margin_fraction", &P::safe_mode_exit_margin_fraction, R::Closed(0, 1), "",
       "safe mode is left once the plan with no goal keeps this share of the baseline spare"},
      {"land_on_reserve", &P::land_on_reserve, R::Finite(), "",
       "the vehicle lands where it is when its charge reaches the reserve and margin"},
      {"land_margin_fraction", &P::land_margin_fraction, R::Closed(0, 0.2), "",
       "of the battery capacity above the reserve at which it lands"},
      {"routine_capture_rate_hz", &P::routine_capture_rate_hz, R::Closed(0, 100), "Hz",
       "frames taken whatever the plan; their capture energy is baseline load"},
      {"storage_capacity_bytes", &P::storage_capacity_bytes, R::Above(0), "bytes",
       "onboard storage for the products the plan makes"},
      {"survey_descent_m", &P::survey_descent_m, R::AtLeast(0), "m",
       "a low-altitude survey descends this far below altitude_m"},
      {"survey_capture_interval_s", &P::survey_capture_interval_s, R::AtLeast(0), "s",
       "between a survey's images"},
      {"commit_lead_s", &P::commit_lead_s, R::AtLeast(0), "s",
       "commit the next observation once the one before is due within this long"},
      {"eta_revision_threshold_s", &P::eta_revision_threshold_s, R::AtLeast(0), "s",
       "report an ETA change larger than this"},
      {"iterations_per_step", &P::iterations_per_step, R::AtLeast(1), "",
       "optimizer iterations per Step"},
      {"stagnant_iterations", &P::stagnant_iterations, R::AtLeast(0), "",
       "a Step stops after this many iterations without a better plan"},
      {"time_budget_s", &P::time_budget_s, R::Above(0), "s", "wall-clock cap per Step"},
      {"seed", &P::seed, R::AtLeast(0), "", "of the optimizer"},
  });
  return table;
}

Status PlannerOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  for (std::size_t i = 0; i < downlink_windows.size(); ++i) {
    const DownlinkWindow& w = downlink_windows[i];
    if (!(w.end_s >= w.start_s && w.start_s >= 0 && w.rate_bytes_per_s >= 0)) {
      return Fail(
          fmt::format("{}.downlink_windows[{}]: expected 0 <= start_s <= end_s and "
                      "rate_bytes_per_s >= 0, got [{}, {}] at {}",
                      source, i, w.start_s, w.end_s, w.rate_bytes_per_s));
    }
  }
  if (home && !IsValidLatLon(home->lat_deg, home->lon_deg)) {
    return Fail(fmt::format("{}.home: expected a valid lat/lon, got {}, {}", source, home->lat_deg,
                            home->lon_deg));
  }
  return Ok();
}

namespace {

// Why the new plan leaves out a goal the previous plan had: put back where it was (or last), it
// either breaks a constraint -- the evaluator names which -- or fits, and then the optimizer
// found a plan that scores more without it.
std::string WhyLeftOut(const RouteProblem& problem, const RouteSolution& best,
                       const RouteSolution& previous, int node) {
  const auto was_at = std::find(previous.visits.begin(), previous.visits.end(), node);
  std::vector<std::size_t> positions = {best.visits.size()};
  if (was_at != previous.visits.end()) {
    // Not ahead of the goal being executed (the fixed prefix).
    const auto at = static_cast<std::size_t>(was_at - previous.visits.begin());
    const std::size_t first = std::min(problem.fixed_prefix.size(), best.visits.size());
    positions.insert(positions.begin(), std::clamp(at, first, best.visits.size()));
  }
  std::string broken;
  for (const std::size_t at : positions) {
    std::vector<int> visits = best.visits;
    visits.insert(visits.begin() + static_cast<std::ptrdiff_t>(at), node);
    auto with_it = EvaluateRoute(problem, visits);
    if (with_it) {
      return fmt::format("swapped out: the plan without it scores {:.2f}, with it {:.2f}",
                         best.value, with_it->value);
    }
    if (broken.empty()) broken = with_it.error().message;
  }
  return "no longer fits the plan: put back, " + broken;
}

}  // namespace

ContinuousPlanner::ContinuousPlanner(const VehicleProfile& profile, const LocalFrame& frame,
                                     PlannerOptions options)
    : profile_(profile),
      frame_(frame),
      options_(options),
      energy_("energy", "Wh", ResourceTimeline::Limit::kFloor,
              options.energy_reserve_fraction * profile.battery_capacity_wh),
      storage_("storage", "bytes", ResourceTimeline::Limit::kCeiling,
               options.storage_capacity_bytes) {
  assert(options_.Validate());
  if (options_.airspeed_mps <= 0) options_.airspeed_mps = profile_.cruise_airspeed_mps;
}

ContinuousPlanner::Tracked* ContinuousPlanner::Find(const std::string& id) {
  const auto it = goals_.find(id);
  return it == goals_.end() ? nullptr : &it->second;
}

std::optional<ObservationState> ContinuousPlanner::StateOf(const std::string& goal_id) const {
  const auto it = goals_.find(goal_id);
  if (it == goals_.end()) return std::nullopt;
  return it->second.state;
}

void ContinuousPlanner::Transition(Tracked& g, ObservationState to, std::string reason,
                                   MissionTime t, PlannerOutput* out) {
  ObservationTransition tr{t, g.goal.id, g.state, to, std::move(reason)};
  g.state = to;
  history_.push_back(tr);
  if (out) {
    out->transitions.push_back(std::move(tr));
  } else {
    pending_transitions_.push_back(std::move(tr));
  }
}

Status ContinuousPlanner::AddGoal(ObservationGoal goal, MissionTime now) {
  if (auto valid = goal.Validate(goal.origin == GoalOrigin::kGround ? "uplink" : "onboard");
      !valid) {
    return valid;
  }
  if (goals_.count(goal.id)) return Fail(fmt::format("goal '{}': id already known", goal.id));
  goal.received_at_s = now;
  goal_list_.push_back(goal);
  Tracked t;
  t.goal = std::move(goal);
  const std::string id = t.goal.id;
  auto [it, inserted] = goals_.emplace(id, std::move(t));
  assert(inserted);
  history_.push_back({now, id, ObservationState::kRequested, ObservationState::kRequested,
                      fmt::format("received from {}", GoalOriginName(it->second.goal.origin))});
  pending_transitions_.push_back(history_.back());
  return Ok();
}

Status ContinuousPlanner::WithdrawGoal(const std::string& goal_id, MissionTime now,
                                       const std::string& reason) {
  Tracked* g = Find(goal_id);
  if (!g) return Fail(fmt::format("goal '{}': not a known goal", goal_id));
  const bool open = g->state == ObservationState::kRequested ||
                    g->state == ObservationState::kPending ||
                    (g->state == ObservationState::kCommitted && !g->started);
  if (!open || g->withdraw_reason) {
    return Fail(fmt::format("goal '{}': cannot be withdrawn: it is {}{}", goal_id,
                            ObservationStateName(g->state),
                            g->withdraw_reason ? " (withdrawal already asked)"
                            : g->state == ObservationState::kCommitted ? " and started"
                                                                       : ""));
  }
  if (g->state == ObservationState::kCommitted) {
    g->withdraw_reason = reason;  // the next Step rescinds it
  } else {
    Transition(*g, ObservationState::kWithdrawn, fmt::format("withdrawn by the ground: {}", reason),
               now, nullptr);
  }
  return Ok();
}

void ContinuousPlanner::ProcessMessage(const ExecutiveMessage& message) {
  if (const auto* u = std::get_if<VehicleStateUpdate>(&message)) {
    state_ = *u;
    if (u->wind_en_mps) {
      // The mean wind over the smoothing time: what the next legs will meet, not the last gust.
      const double dt = last_wind_t_ ? std::max(0.0, u->t - *last_wind_t_) : 0.0;
      const double alpha =
          last_wind_t_
              ? (options_.wind_smoothing_s > 0 ? dt / (options_.wind_smoothing_s + dt) : 1.0)
              : 1.0;
      wind_en_mps_ += alpha * (*u->wind_en_mps - wind_en_mps_);
      last_wind_t_ = u->t;
      hold_power_sum_w_ += profile_.HoldPowerW(u->wind_en_mps->norm(), options_.altitude_m);
      ++wind_samples_;
    }
    energy_.Record(u->t, u->battery_soc * profile_.battery_capacity_wh);
    storage_.Record(u->t, storage_used_bytes_);
    position_.Record(u->t, u->position);
    return;
  }
  if (const auto* s = std::get_if<ActivityStatus>(&message)) {
    if (s->id == kEndActivityId) {
      if (s->state == ActivityState::kStarted) return;
      end_committed_ = false;
      end_reached_ = s->state == ActivityState::kCompleted;
      return;
    }
    Tracked* g = Find(s->observation_id.empty() ? s->id : s->observation_id);
    if (!g || g->state != ObservationState::kCommitted) return;
    switch (s->state) {
      case ActivityState::kStarted:
        g->started = true;
        break;
      case ActivityState::kCompleted:
        storage_used_bytes_ += g->goal.storage_bytes;
        Transition(*g, ObservationState::kExecuted,
                   s->miss_distance_m ? fmt::format("{} ({:.1f} m from the target)", s->reason,
                                                    *s->miss_distance_m)
                                      : s->reason,
                   s->t, nullptr);
        break;
      case ActivityState::kFailed:
        Transition(*g, ObservationState::kFailed, s->reason, s->t, nullptr);
        break;
    }
    return;
  }
  if (const auto* r = std::get_if<RescindReply>(&message)) {
    Tracked* g = Find(r->id);
    if (!g || g->state != ObservationState::kCommitted) return;
    g->rescind_requested = false;
    const std::optional<std::string> withdrawal = std::exchange(g->withdraw_reason, std::nullopt);
    if (r->honoured && withdrawal) {
      Transition(*g, ObservationState::kWithdrawn,
                 fmt::format("withdrawn by the ground: {} (rescind honoured)", *withdrawal), r->t,
                 nullptr);
    } else if (r->honoured) {
      ++flips_[g->goal.id];
      Transition(*g, ObservationState::kRequested, fmt::format("rescind honoured ({})", r->reason),
                 r->t, nullptr);
    } else if (withdrawal) {
      Transition(*g, ObservationState::kCommitted,
                 fmt::format("withdrawal refused: the executive has it ({})", r->reason), r->t,
                 nullptr);
      g->started = true;
    } else {
      // The executive has it; the plan must now keep it where it is.
      g->started = true;
    }
  }
}

void ContinuousPlanner::RecordDownlink(MissionTime t, double bytes) {
  storage_used_bytes_ = std::max(0.0, storage_used_bytes_ - bytes);
  storage_.Record(t, storage_used_bytes_);
}

double ContinuousPlanner::ProjectStorage(MissionTime now,
                                         std::vector<std::pair<MissionTime, double>> additions,
                                         std::vector<TimelineSample>* samples,
                                         std::vector<PlannedDownlink>* downlinks) const {
  // Event times: each observation's data arriving, and each window opening and closing.
  std::vector<MissionTime> times{now, options_.mission_end_s};
  for (const auto& [t, b] : additions) times.push_back(t);
  for (const DownlinkWindow& w : options_.downlink_windows) {
    times.push_back(w.start_s);
    times.push_back(w.end_s);
  }
  std::sort(times.begin(), times.end());
  std::sort(additions.begin(), additions.end());
  std::vector<double> drained(options_.downlink_windows.size(), 0.0);
  double level = storage_used_bytes_;
  double peak = level;
  std::size_t next_add = 0;
  MissionTime t_prev = now;
  for (MissionTime t : times) {
    if (t < now || t > options_.mission_end_s) continue;
    for (std::size_t i = 0; i < options_.downlink_windows.size(); ++i) {
      const DownlinkWindow& w = options_.downlink_windows[i];
      const double overlap = std::min(t, w.end_s) - std::max(t_prev, w.start_s);
      if (overlap <= 0) continue;
      const double sent = std::min(level, overlap * w.rate_bytes_per_s);
      drained[i] += sent;
      level -= sent;
    }
    while (next_add < additions.size() && additions[next_add].first <= t) {
      level += additions[next_add++].second;
    }
    peak = std::max(peak, level);
    if (samples && (samples->empty() || samples->back().t != t || samples->back().value != level)) {
      samples->push_back({t, level});
    }
    t_prev = t;
  }
  if (downlinks) {
    for (std::size_t i = 0; i < options_.downlink_windows.size(); ++i) {
      const DownlinkWindow& w = options_.downlink_windows[i];
      if (w.end_s <= now || w.start_s >= options_.mission_end_s) continue;
      downlinks->push_back(
          {std::max(w.start_s, now), std::min(w.end_s, options_.mission_end_s), drained[i]});
    }
    std::sort(
        downlinks->begin(), downlinks->end(),
        [](const PlannedDownlink& a, const PlannedDownlink& b) { return a.start_s < b.start_s; });
  }
  return peak;
}

ContinuousPlanner::ServiceCost ContinuousPlanner::CostOf(const ObservationGoal& goal) const {
  ServiceCost c;
  c.duration_s = goal.duration_s;
  c.energy_wh = goal.energy_wh + profile_.CaptureEnergyWh();
  if (goal.kind == ObservationKind::kLowAltitudeSurvey) {
    const double rate = profile_.max_climb_rate_mps;
    const double each_way_s = rate > 0 ? options_.survey_descent_m / rate : 0.0;
    const int images =
        2 + (options_.survey_capture_interval_s > 0
                 ? static_cast<int>(goal.duration_s / options_.survey_capture_interval_s)
                 : 0);
    c.duration_s += 2 * each_way_s;
    c.energy_wh += profile_.ClimbPowerW(rate) * 2 * each_way_s / 3600.0 +
                   (images - 1) * profile_.CaptureEnergyWh();
  }
  return c;
}

CommittedActivity ContinuousPlanner::ToActivity(const Tracked& g) const {
  CommittedActivity a;
  a.id = g.goal.id;
  a.observation_id = g.goal.id;
  a.target = g.goal.target;
  a.tolerance_m = g.goal.tolerance_m;
  a.airspeed_mps = options_.airspeed_mps;
  a.camera = CameraId::kScience;
  switch (g.goal.kind) {
    case ObservationKind::kImage:
      a.kind = g.goal.duration_s > 0 ? ActivityKind::kStationKeep : ActivityKind::kImage;
      break;
    case ObservationKind::kLowAltitudeSurvey:
      a.kind = ActivityKind::kSurvey;
      a.survey_altitude_m = options_.altitude_m - options_.survey_descent_m;
      a.cruise_altitude_m = options_.altitude_m;
      a.capture_interval_s = options_.survey_capture_interval_s;
      break;
    case ObservationKind::kSondeDrop:
      a.kind = ActivityKind::kSondeRelease;
      break;
  }
  a.radius_m = g.goal.tolerance_m;
  a.duration_s = g.goal.duration_s;
  if (g.goal.window_open_s) a.window_open_s = *g.goal.window_open_s;
  a.deadline_s =
      std::min(options_.mission_end_s,
               g.goal.window_close_s.value_or(options_.mission_end_s) + CostOf(g.goal).duration_s);
  return a;
}

std::optional<CommittedActivity> ContinuousPlanner::ActivityFor(const std::string& goal_id) const {
  if (goal_id == kEndActivityId && state_) {
    // After the plan's last observation: home, or a hold over the last target.
    const GeoPoint last = plan_.observations.empty()
                              ? state_->position
                              : goals_.at(plan_.observations.back().goal_id).goal.target;
    return EndActivity(plan_.made_at_s, options_.home.has_value(), last);
  }
  const auto it = goals_.find(goal_id);
  if (it == goals_.end()) return std::nullopt;
  return ToActivity(it->second);
}

CommittedActivity ContinuousPlanner::EndActivity(MissionTime now, bool home,
                                                 const GeoPoint& here) const {
  CommittedActivity a;
  a.id = kEndActivityId;
  a.interruptible = true;
  a.airspeed_mps = options_.airspeed_mps;
  a.deadline_s = std::numeric_limits<double>::infinity();  // it runs until the mission ends
  if (home && options_.home) {
    a.kind = ActivityKind::kTraverse;
    a.target = *options_.home;
    a.target.alt_m = 0;
    a.tolerance_m = options_.home_tolerance_m;
  } else {
    a.kind = ActivityKind::kStationKeep;
    a.target = here;
    a.target.alt_m = 0;
    a.radius_m = profile_.station_keep_radius_m;
    a.tolerance_m = profile_.station_keep_radius_m;
    a.duration_s = std::max(0.0, options_.mission_end_s - now);
  }
  return a;
}

PlannerMetrics ContinuousPlanner::metrics() const {
  PlannerMetrics m;
  for (const auto& [id, n] : flips_) {
    if (n > m.max_goal_replan_flips) {
      m.max_goal_replan_flips = n;
      m.most_flipped_goal = id;
    }
  }
  m.idle_s_with_requested_goals = idle_s_;
  m.safe_mode = safe_mode_ || safe_mode_exits_ > 0;
  m.safe_mode_exits = safe_mode_exits_;
  return m;
}

Unscheduled ContinuousPlanner::Explain(const RouteProblem& p, const RouteProblem& tight,
                                       const std::vector<int>& visits, int node) const {
  Unscheduled u;
  u.goal_id = p.nodes[static_cast<std::size_t>(node)].id;
  // Its cheapest insertion, measured without the limits: what it would use of each.
  RouteProblem free = p;
  free.energy_budget_wh = std::numeric_limits<double>::infinity();
  free.storage_budget_bytes = std::numeric_limits<double>::infinity();
  free.nodes[kRouteEndNode].window_close_s = std::numeric_limits<double>::infinity();
  for (std::size_t i = kRouteFirstGoalNode; i < free.nodes.size(); ++i) {
    free.nodes[i].window_close_s = std::numeric_limits<double>::infinity();
  }
  std::optional<RouteSolution> cheapest;
  std::vector<int> cheapest_visits;
  const std::size_t first = std::min(p.fixed_prefix.size(), visits.size());
  for (std::size_t at = first; at <= visits.size(); ++at) {
    std::vector<int> with = visits;
    with.insert(with.begin() + static_cast<std::ptrdiff_t>(at), node);
    auto r = EvaluateRoute(free, with);
    if (r && (!cheapest || r->energy_wh < cheapest->energy_wh)) {
      cheapest = *r;
      cheapest_visits = with;
    }
  }
  if (!cheapest) {
    u.resource = "time";
    u.reason = "cannot be put into the plan at any position";
    return u;
  }
  const RouteSolution& c = *cheapest;
  // The binding constraint, with how much more it would take.
  double late_s = 0;
  bool own_window = false;  // else the latest start is the mission's end
  for (std::size_t k = 0; k < c.visits.size(); ++k) {
    const RouteNode& n = p.nodes[static_cast<std::size_t>(c.visits[k])];
    if (c.service_start_s[k] - n.window_close_s > late_s) {
      late_s = c.service_start_s[k] - n.window_close_s;
      own_window = n.window_close_s < options_.mission_end_s - kRouteTolerance;
    }
  }
  if (late_s > kRouteTolerance && !own_window) {
    u.resource = "time";
    u.short_by = late_s;
    u.unit = "s";
    u.reason = fmt::format(
        "does not fit: time: the plan with it reaches a visit {:.0f} s after the mission's end",
        late_s);
    return u;
  }
  if (late_s > kRouteTolerance) {
    u.resource = "window";
    u.short_by = late_s;
    u.unit = "s";
    u.reason = fmt::format(
        "does not fit: time window: the plan with it starts a visit {:.0f} s after its window "
        "closes",
        late_s);
    return u;
  }
  const double over_s = c.end_time_s - p.deadline_s();
  const double over_wh = c.energy_wh - p.energy_budget_wh;
  const double over_bytes = c.storage_bytes - p.storage_budget_bytes;
  if (over_wh > kRouteTolerance) {
    u.resource = "energy";
    u.short_by = over_wh;
    u.unit = "Wh";
    u.reason = fmt::format(
        "does not fit: energy: the plan with it needs {:.1f} Wh above the hold until the end, "
        "{:.1f} Wh are left above the reserve and margin (short by {:.1f} Wh)",
        c.energy_wh, p.energy_budget_wh, over_wh);
    return u;
  }
  if (over_s > kRouteTolerance) {
    u.resource = "time";
    u.short_by = over_s;
    u.unit = "s";
    u.reason = fmt::format(
        "does not fit: time: the plan with it ends at {:.0f} s, after the mission's end at "
        "{:.0f} s (late by {:.0f} s)",
        c.end_time_s, p.deadline_s(), over_s);
    return u;
  }
  if (over_bytes > kRouteTolerance) {
    u.resource = "storage";
    u.short_by = over_bytes / 1e6;
    u.unit = "MB";
    u.reason = fmt::format("does not fit: storage: short by {:.1f} MB", over_bytes / 1e6);
    return u;
  }
  if (!EvaluateRoute(tight, cheapest_visits)) {
    const double margin_wh = std::max(0.0, c.energy_wh - tight.energy_budget_wh);
    const double margin_s = std::max(0.0, c.end_time_s - tight.deadline_s());
    u.resource = "margin";
    u.short_by = margin_wh > 0 ? margin_wh : margin_s;
    u.unit = margin_wh > 0 ? "Wh" : "s";
    u.reason = fmt::format(
        "fits, but inside the margin a new goal must leave: {:.1f} Wh and {:.0f} s short of it",
        margin_wh, margin_s);
    return u;
  }
  u.resource = "value";
  u.reason = "fits; left out for goals worth more";
  return u;
}

double ContinuousPlanner::ForecastHoldPowerW() const {
  // The mean over a normal spread of wind speeds about the forecast, by three-point Gauss-Hermite
  // quadrature: exact for the cubic of the propulsion power (away from the airspeed limits).
  const double mu = options_.forecast_wind_speed_mps;
  const double d = std::sqrt(3.0) * options_.forecast_wind_stddev_mps;
  const auto at = [&](double w) {
    return profile_.HoldPowerW(std::max(0.0, w), options_.altitude_m);
  };
  return (4 * at(mu) + at(mu - d) + at(mu + d)) / 6;
}

void ContinuousPlanner::ShedEverythingFor(const SafeModeEntry& entry, const std::string& why,
                                          const CommittedActivity& end, MissionTime now,
                                          PlannerOutput* out) {
  safe_mode_ = true;
  for (auto& [id, g] : goals_) {
    if (g.state == ObservationState::kPending) {
      Transition(g, ObservationState::kRequested, "shed: " + why, now, out);
    } else if (g.state == ObservationState::kCommitted) {
      Transition(g, ObservationState::kFailed, "aborted: " + why, now, out);
    }
  }
  plan_order_.clear();
  out->commits.push_back(end);
  end_committed_ = true;
  end_reached_ = false;
  out->safe_mode = entry;
  out->plan_changed = true;
}

void ContinuousPlanner::Land(MissionTime now, PlannerOutput* out) {
  landed_ = true;
  SafeModeEntry entry;
  entry.t = now;
  entry.energy_wh = state_->battery_soc * profile_.battery_capacity_wh;
  entry.needed_wh = energy_.limit();
  entry.activity = "land";
  entry.fault = "energy at the reserve";
  const double from_home_m =
      options_.home
          ? (frame_.ToEnu(state_->position) - frame_.ToEnu(*options_.home)).head<2>().norm()
          : 0.0;
  entry.reason = fmt::format(
      "energy: {:.1f} Wh left, the reserve ({:.1f} Wh) and the landing margin reached; every goal "
      "shed, landed {:.0f} m from home, {:.0f} min before the end",
      entry.energy_wh, entry.needed_wh, from_home_m,
      std::max(0.0, options_.mission_end_s - now) / 60.0);
  CommittedActivity land;
  land.id = kEndActivityId;
  land.kind = ActivityKind::kLand;
  land.target = state_->position;
  land.deadline_s = std::numeric_limits<double>::infinity();
  ShedEverythingFor(entry, "landed (" + entry.reason + ")", land, now, out);
}

void ContinuousPlanner::EnterSafeMode(MissionTime now, double energy_wh, double needed_wh,
                                      double home_wh, double hold_w, PlannerOutput* out) {
  SafeModeEntry entry;
  entry.t = now;
  entry.energy_wh = energy_wh;
  entry.needed_wh = needed_wh;
  // Home when the battery still gets there and holds to the end; else the least-power hold.
  const double remaining_s = std::max(0.0, options_.mission_end_s - now);
  const bool go_home = options_.home && energy_wh - home_wh - hold_w * remaining_s / 3600.0 >= 0;
  entry.activity = go_home ? "return-home" : "hold";
  entry.fault = "energy reserve unreachable";
  entry.reason = fmt::format(
      "energy: {:.1f} Wh left, the plan with no goal needs {:.1f} Wh to the end with the "
      "reserve; every goal shed, {}",
      energy_wh, needed_wh, go_home ? "flying home" : "holding where it is (least power)");
  ShedEverythingFor(entry, "safe mode (" + entry.reason + ")",
                    EndActivity(now, go_home, state_->position), now, out);
}

void ContinuousPlanner::CheckSafeMode(MissionTime now, double energy_wh, double spare_wh,
                                      double needed_wh, double exit_margin_wh, double home_wh,
                                      double hold_w, PlannerOutput* out) {
  // Both ways confirmed over safe_mode_confirm_s of Steps, so one noisy estimate never sheds the
  // mission nor brings it back.
  const auto confirmed = [&](bool holds, std::optional<MissionTime>& since) {
    if (!holds) {
      since.reset();
      return false;
    }
    if (!since) since = now;
    return now - *since >= options_.safe_mode_confirm_s;
  };
  if (!safe_mode_) {
    if (confirmed(spare_wh < -kRouteTolerance, reserve_unreachable_since_)) {
      reserve_unreachable_since_.reset();
      EnterSafeMode(now, energy_wh, needed_wh, home_wh, hold_w, out);
    }
    return;
  }
  if (confirmed(spare_wh - exit_margin_wh > kRouteTolerance, reserve_regained_since_)) {
    reserve_regained_since_.reset();
    safe_mode_ = false;
    ++safe_mode_exits_;
    SafeModeExit exit;
    exit.t = now;
    exit.energy_wh = energy_wh;
    exit.needed_wh = needed_wh + exit_margin_wh;
    exit.reason = fmt::format(
        "energy: {:.1f} Wh left, {:.1f} Wh more than the plan with no goal needs to the end with "
        "the reserve, for {:.0f} s (the exit margin is {:.1f} Wh); goals are planned again",
        energy_wh, spare_wh, options_.safe_mode_confirm_s, exit_margin_wh);
    out->safe_mode_exit = std::move(exit);
    out->plan_changed = true;
  }
}

PlannerOutput ContinuousPlanner::Step(MissionTime now) {
  const auto wall_start = std::chrono::steady_clock::now();
  PlannerOutput out;
  out.transitions = std::move(pending_transitions_);
  pending_transitions_.clear();
  if (!state_) return out;  // nothing to plan from until the executive reports where we are
  if (landed_) return out;  // the mission is over
  if (options_.land_on_reserve &&
      state_->battery_soc <= options_.energy_reserve_fraction + options_.land_margin_fraction) {
    Land(now, &out);
    return out;
  }
  ++step_count_;
  // Idle time: the plan since the last Step was empty while some goal was requested.
  if (last_step_t_ && plan_.observations.empty()) {
    const bool requested = std::any_of(goals_.begin(), goals_.end(), [](const auto& kv) {
      return kv.second.state == ObservationState::kRequested;
    });
    if (requested) idle_s_ += std::max(0.0, now - *last_step_t_);
  }
  last_step_t_ = now;

  // Routing problem: start where the vehicle is now, candidates are the goals still open.
  const TraverseModel traverse(profile_, options_.airspeed_mps, options_.altitude_m, wind_en_mps_);
  std::vector<Tracked*> candidates;
  std::vector<Tracked*> withdrawing;  // committed, the ground wants them back: rescinded below
  Tracked* executing = nullptr;
  for (auto& [id, g] : goals_) {
    if (g.state == ObservationState::kExecuted || g.state == ObservationState::kFailed ||
        g.state == ObservationState::kWithdrawn) {
      continue;
    }
    if (g.withdraw_reason && g.started) {
      // It started before the rescind could be asked: it executes after all.
      Transition(g, g.state,
                 fmt::format("withdrawal refused: already started ({})", *g.withdraw_reason), now,
                 &out);
      g.withdraw_reason.reset();
    }
    if (g.withdraw_reason) {
      withdrawing.push_back(&g);
      continue;
    }
    if (g.state == ObservationState::kCommitted && g.started) executing = &g;
    if (!safe_mode_) candidates.push_back(&g);
  }
  // Sondes are counted, not metered: only as many sonde drops as the vehicle still carries take
  // part, the one under way and committed ones first, then by priority.
  std::vector<Tracked*> sonde_goals;
  for (Tracked* g : candidates) {
    if (g->goal.kind == ObservationKind::kSondeDrop) sonde_goals.push_back(g);
  }
  const auto sonde_rank = [](const Tracked* g) {
    return std::tuple(g->state == ObservationState::kCommitted ? 0 : 1, -g->goal.priority,
                      g->goal.id);
  };
  std::sort(sonde_goals.begin(), sonde_goals.end(),
            [&](const Tracked* a, const Tracked* b) { return sonde_rank(a) < sonde_rank(b); });
  const auto sondes = static_cast<std::size_t>(std::max(0, state_->sondes_remaining));
  for (std::size_t i = sondes; i < sonde_goals.size(); ++i) {
    Tracked* g = sonde_goals[i];
    candidates.erase(std::find(candidates.begin(), candidates.end(), g));
    if (g->state == ObservationState::kPending) {
      Transition(
          *g, ObservationState::kRequested,
          fmt::format("no sonde left for it: {} remaining, kept for higher-priority sites", sondes),
          now, &out);
    }
  }
  RouteProblem p;
  p.start_time_s = now;
  std::vector<Eigen::Vector2d> where;
  RouteNode start{"start", 0, 0, now, now, 0, 0};
  RouteNode end{"end", 0, 0, 0, options_.mission_end_s, 0, 0};
  p.nodes = {start, end};
  where.push_back(frame_.ToEnu(state_->position).head<2>());
  where.push_back(options_.home ? frame_.ToEnu(*options_.home).head<2>() : where[0]);
  // Energy: holding station until the mission ends is the baseline every plan pays (with the
  // camera frames the mission takes anyway); a goal costs what flying to it and observing it
  // draws above that baseline. The reserve and a margin for the model's error stay untouched.
  const double rtg = profile_.rtg_power_w;
  const double routine_w = profile_.power.capture_energy_j * options_.routine_capture_rate_hz;
  // Holding is most of the mission's remaining time, in winds still to come: it is costed at the
  // mean wind speed seen so far (the best forecast onboard), not at the last estimate.
  // An outlook knows the winds to come where the plan ends and holds (home, or here without one).
  double hold_mean_w = 0;
  if (outlook_) {
    const std::vector<double> speeds = outlook_->HoldWindSpeedsMps(
        {where[kRouteEndNode]}, now, std::max(now, options_.mission_end_s));
    assert(!speeds.empty());
    for (double v : speeds) hold_mean_w += profile_.HoldPowerW(v, options_.altitude_m);
    hold_mean_w /= static_cast<double>(speeds.size());
  } else {
    const double prior_samples = options_.forecast_weight_s / options_.wind_sample_interval_s;
    hold_mean_w = wind_samples_ + prior_samples > 0
                      ? (hold_power_sum_w_ + prior_samples * ForecastHoldPowerW()) /
                            (static_cast<double>(wind_samples_) + prior_samples)
                      : profile_.HoldPowerW(0, options_.altitude_m);
  }
  const double hold_w = std::max(0.0, hold_mean_w + routine_w - rtg);
  const double cruise_extra_w = std::max(0.0, traverse.CruisePowerW() + routine_w - rtg - hold_w);
  const double energy_now_wh = state_->battery_soc * profile_.battery_capacity_wh;
  const double reserve_wh = energy_.limit();
  const double remaining_s = std::max(0.0, options_.mission_end_s - now);
  const double baseline_wh = hold_w * remaining_s / 3600.0;
  const double margin_wh = options_.energy_margin_fraction * baseline_wh;
  const double above_floor_wh = energy_now_wh - reserve_wh - baseline_wh;
  p.energy_budget_wh = std::max(0.0, above_floor_wh - margin_wh);
  // The reserve cannot be kept even by the plan with no goal (straight home, or holding where
  // it is, until the end): a fault, or a model error beyond the margin. Safe mode.
  double home_wh = 0;
  // The wind of a leg: the estimate, or what the outlook knows along it.
  const auto leg_wind = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return outlook_ ? outlook_->LegWindEnMps(a, b, now, std::max(now, options_.mission_end_s))
                    : wind_en_mps_;
  };
  if (options_.home) {
    const TraverseEstimate leg =
        traverse.Leg(where[kRouteStartNode], where[kRouteEndNode],
                     leg_wind(where[kRouteStartNode], where[kRouteEndNode]));
    home_wh = leg.reachable ? cruise_extra_w * leg.duration_s / 3600.0
                            : std::numeric_limits<double>::infinity();
  }
  CheckSafeMode(now, energy_now_wh, above_floor_wh - home_wh, reserve_wh + baseline_wh + home_wh,
                options_.safe_mode_exit_margin_fraction * baseline_wh, home_wh, hold_w, &out);
  if (safe_mode_) {
    candidates.clear();
    executing = nullptr;
  }
  // Storage: the budget first counts what the downlink windows ahead can drain; if the projected
  // timeline then overflows (data acquired before the pass that would drain it), the budget is cut
  // by the overflow and the plan repaired, down to the no-downlink budget that is always safe.
  const double free_bytes = std::max(0.0, options_.storage_capacity_bytes - storage_used_bytes_);
  double drain_ahead_bytes = 0;
  for (const DownlinkWindow& w : options_.downlink_windows) {
    const double overlap = std::min(w.end_s, options_.mission_end_s) - std::max(w.start_s, now);
    if (overlap > 0) drain_ahead_bytes += overlap * w.rate_bytes_per_s;
  }
  p.storage_budget_bytes = free_bytes + drain_ahead_bytes;
  std::map<std::string, int> node_of;
  for (Tracked* g : candidates) {
    RouteNode n;
    n.id = g->goal.id;
    n.value = g->goal.priority;
    const ServiceCost cost = CostOf(g->goal);
    n.service_s = cost.duration_s;
    n.window_open_s = g->goal.window_open_s.value_or(0.0);
    n.window_close_s = g->goal.window_close_s.value_or(options_.mission_end_s);
    n.service_energy_wh = cost.energy_wh;
    n.storage_bytes = g->goal.storage_bytes;
    node_of[n.id] = p.size();
    p.nodes.push_back(n);
    where.push_back(frame_.ToEnu(g->goal.target).head<2>());
  }
  const int n = p.size();
  p.travel_s.assign(static_cast<std::size_t>(n) * n, 0.0);
  p.travel_energy_wh.assign(static_cast<std::size_t>(n) * n, 0.0);
  std::vector<double> expected_travel_wh(static_cast<std::size_t>(n) * n, 0.0);
  // A leg the wind makes impossible gets a time past the mission's end instead of infinity, so the
  // problem stays finite and the optimizer simply never uses it.
  const double unreachable_s = 10.0 * (options_.mission_end_s - now) + 1e6;
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      if (a == b || b == kRouteStartNode || a == kRouteEndNode) continue;
      if (b == kRouteEndNode && !options_.home)
        continue;  // free end: finish where the last goal is
      const Eigen::Vector2d wind = leg_wind(where[a], where[b]);
      const TraverseEstimate leg = traverse.Leg(where[a], where[b], wind);
      const double s = leg.reachable ? leg.duration_s : unreachable_s;
      const auto at = static_cast<std::size_t>(a) * n + b;
      p.travel_s[at] = s;
      expected_travel_wh[at] = cruise_extra_w * s / 3600.0;
      // Energy is a hard limit: it is budgeted for the slower of a stronger and a weaker wind
      // than estimated (a headwind leg with more of it, a tailwind leg with less). An outlook's
      // wind is known, not estimated.
      double budget_s = s;
      const double band = outlook_ ? 0.0 : options_.wind_uncertainty_fraction;
      for (const double scale : {1 + band, 1 - band}) {
        const TraverseEstimate l = traverse.Leg(where[a], where[b], scale * wind);
        budget_s = std::max(budget_s, l.reachable ? l.duration_s : unreachable_s);
      }
      p.travel_energy_wh[at] = cruise_extra_w * budget_s / 3600.0;
    }
  }
  if (executing) p.fixed_prefix = {node_of.at(executing->goal.id)};

  // Warm start: the previous plan, in its order, with the executing goal first.
  RouteSolution warm;
  for (const std::string& id : plan_order_) {
    const auto it = node_of.find(id);
    if (it != node_of.end()) warm.visits.push_back(it->second);
  }
  RouteOptimizerOptions opt;
  opt.max_iterations = options_.iterations_per_step;
  opt.max_stagnant_iterations = options_.stagnant_iterations;
  opt.time_limit_s = options_.time_budget_s;
  opt.seed = options_.seed + static_cast<std::uint64_t>(step_count_);
  // Re-planning after an update from a warm start: small destroy steps, no annealing, quick
  // returns to the best plan (the optimizer's recipe for responsive replanning).
  opt.temperature_fraction = 0.0;
  opt.max_removal_fraction = 0.2;
  opt.restart_stagnant_iterations = 20;
  opt.neighbor_count = 15;
  RouteOptimizerSummary summary = OptimizeRoute(p, opt, &warm);
  const auto storage_peak = [&](const RouteSolution& s) {
    std::vector<std::pair<MissionTime, double>> adds;
    for (std::size_t i = 0; i < s.visits.size(); ++i) {
      adds.emplace_back(s.service_start_s[i], p.nodes[s.visits[i]].storage_bytes);
    }
    return ProjectStorage(now, std::move(adds), nullptr);
  };
  for (int round = 0; round < 4; ++round) {
    const double overflow = storage_peak(summary.best) - options_.storage_capacity_bytes;
    if (overflow <= 1e-6 || p.storage_budget_bytes <= free_bytes) break;
    p.storage_budget_bytes =
        round == 3 ? free_bytes : std::max(free_bytes, p.storage_budget_bytes - overflow);
    const RouteSolution previous = summary.best;
    std::vector<int> shed_before = summary.shed_by_repair;
    summary = OptimizeRoute(p, opt, &previous);
    summary.shed_by_repair.insert(summary.shed_by_repair.end(), shed_before.begin(),
                                  shed_before.end());
  }
  const std::set<int> shed(summary.shed_by_repair.begin(), summary.shed_by_repair.end());

  // A goal being flown to that can no longer be achieved even alone, with the expected winds and
  // no margin (reached after the mission's end or its window, or the reserve crossed with it),
  // confirmed over safe_mode_confirm_s: aborted, so the vehicle stops chasing it and the plan
  // goes on without it.
  if (executing && !executing->abort_requested) {
    RouteProblem loose = p;
    loose.energy_budget_wh = std::max(0.0, above_floor_wh);
    loose.travel_energy_wh = expected_travel_wh;
    loose.fixed_prefix.clear();
    const auto alone = EvaluateRoute(loose, {node_of.at(executing->goal.id)});
    if (alone) {
      executing_unachievable_since_.reset();
    } else {
      if (!executing_unachievable_since_) executing_unachievable_since_ = now;
      if (now - *executing_unachievable_since_ >= options_.safe_mode_confirm_s) {
        executing->abort_requested = true;
        executing_unachievable_since_.reset();
        out.aborts.push_back(
            {executing->goal.id, "no longer achievable: " + alone.error().message});
      }
    }
  } else if (!executing) {
    executing_unachievable_since_.reset();
  }

  // Hysteresis: a goal new to the plan stays in only if the plan keeps the addition margins
  // (the best value first); goals already in the plan stay while they fit at all.
  // A goal that already left the plan n >= 2 times needs n times the margins to come back: over
  // a long mission the estimates drift back and forth, and each return would be one more flip.
  const auto tightened = [&](int times) {
    RouteProblem t = p;
    t.energy_budget_wh =
        std::max(0.0, p.energy_budget_wh - times * options_.add_margin_energy_fraction *
                                               profile_.battery_capacity_wh);
    t.nodes[kRouteEndNode].window_close_s =
        p.deadline_s() -
        times * std::max(options_.add_margin_s,
                         options_.add_margin_time_fraction * std::max(0.0, p.deadline_s() - now));
    return t;
  };
  const auto margin_times = [&](int v) {
    const auto f = flips_.find(p.nodes[static_cast<std::size_t>(v)].id);
    return std::max(1, f == flips_.end() ? 0 : f->second);
  };
  const RouteProblem tight = tightened(1);
  std::map<int, RouteProblem> tighter;  // by margin_times > 1
  const auto tight_for = [&](int v) -> const RouteProblem& {
    const int times = margin_times(v);
    if (times == 1) return tight;
    auto [it, added] = tighter.try_emplace(times);
    if (added) it->second = tightened(times);
    return it->second;
  };
  RouteSolution best = summary.best;
  if (summary.termination_type != RouteTermination::kInfeasiblePrefix) {
    const auto in_plan_before = [&](int v) {
      const Tracked* g = Find(p.nodes[static_cast<std::size_t>(v)].id);
      return g->state != ObservationState::kRequested;
    };
    std::vector<int> additions;
    for (int v : best.visits) {
      if (!in_plan_before(v)) additions.push_back(v);
    }
    const bool returning =
        std::any_of(additions.begin(), additions.end(), [&](int v) { return margin_times(v) > 1; });
    if (!additions.empty() && (returning || !EvaluateRoute(tight, best.visits))) {
      std::sort(additions.begin(), additions.end(), [&](int a, int b) {
        return std::tuple(-p.nodes[a].value, p.nodes[a].id) <
               std::tuple(-p.nodes[b].value, p.nodes[b].id);
      });
      std::set<int> accepted;
      const auto route_with = [&](const std::set<int>& extra) {
        std::vector<int> visits;
        for (int v : best.visits) {
          if (in_plan_before(v) || extra.count(v)) visits.push_back(v);
        }
        return visits;
      };
      for (int v : additions) {
        std::set<int> trial = accepted;
        trial.insert(v);
        if (EvaluateRoute(tight_for(v), route_with(trial))) accepted = trial;
      }
      std::vector<int> visits = route_with(accepted);
      // A goal the optimizer swapped out for a refused addition goes back where it was, if it
      // still fits.
      for (int v : warm.visits) {
        if (std::find(visits.begin(), visits.end(), v) != visits.end()) continue;
        for (std::size_t at = std::min(p.fixed_prefix.size(), visits.size()); at <= visits.size();
             ++at) {
          std::vector<int> with = visits;
          with.insert(with.begin() + static_cast<std::ptrdiff_t>(at), v);
          if (EvaluateRoute(p, with)) {
            visits = std::move(with);
            break;
          }
        }
      }
      auto evaluated = EvaluateRoute(p, visits);
      assert(evaluated);  // pending goals of a feasible plan, less some, with the prefix first
      if (evaluated) best = *evaluated;
    }
  }

  // Commitment: goals still in the plan after the repair are not swapped out for others unless
  // that gains swap_margin_fraction of value (else two alternatives trade places on each noisy
  // estimate).
  if (summary.termination_type != RouteTermination::kInfeasiblePrefix) {
    std::vector<int> kept;
    bool dropped = false;
    for (int v : warm.visits) {
      if (shed.count(v)) continue;
      kept.push_back(v);
      dropped |= std::find(best.visits.begin(), best.visits.end(), v) == best.visits.end();
    }
    if (dropped) {
      if (auto stay = EvaluateRoute(p, kept)) {
        // With what fits of the new plan's additions, with the margins.
        for (int v : best.visits) {
          if (std::find(kept.begin(), kept.end(), v) != kept.end()) continue;
          std::vector<int> with = stay->visits;
          with.push_back(v);
          if (EvaluateRoute(tight, with)) stay = EvaluateRoute(p, with);
        }
        if (best.value < stay->value * (1 + options_.swap_margin_fraction)) best = *stay;
      }
    }
  }

  // The new plan: diff it against the goals' states.
  std::vector<std::string> order;
  for (int v : best.visits) order.push_back(p.nodes[v].id);
  const std::set<std::string> in_plan(order.begin(), order.end());
  for (Tracked* g : candidates) {
    const bool planned = in_plan.count(g->goal.id) > 0;
    if (g->state == ObservationState::kRequested && planned) {
      Transition(*g, ObservationState::kPending,
                 "added to the plan: it fits in time, energy and storage, with the margins", now,
                 &out);
      last_unscheduled_.erase(g->goal.id);
    } else if (g->state == ObservationState::kPending && !planned) {
      const int node = node_of.at(g->goal.id);
      ++flips_[g->goal.id];
      Transition(*g, ObservationState::kRequested,
                 shed.count(node) > 0
                     ? "deleted to repair the plan: no longer fits (lowest value per cost)"
                     : WhyLeftOut(p, best, warm, node),
                 now, &out);
    }
  }
  // Every requested goal left out says why, with the numbers, when its reason changes.
  for (Tracked* g : candidates) {
    if (g->state != ObservationState::kRequested) continue;
    const int node = node_of.at(g->goal.id);
    Unscheduled u = Explain(p, tight_for(node), best.visits, node);
    std::string& last = last_unscheduled_[g->goal.id];
    if (last != u.resource) {
      last = u.resource;
      out.unscheduled.push_back(std::move(u));
    }
  }
  // A committed observation that the plan dropped or no longer takes next goes back to the
  // executive as a rescind request; the reply decides its state.
  const std::string next_id =
      executing ? (order.size() > 1 ? order[1] : "") : (order.empty() ? "" : order[0]);
  for (Tracked* g : candidates) {
    if (g->state != ObservationState::kCommitted || g->started || g->rescind_requested) continue;
    if (g->goal.id == next_id) continue;
    g->rescind_requested = true;
    out.rescinds.push_back({g->goal.id, in_plan.count(g->goal.id)
                                            ? "the plan now takes another goal first"
                                            : "no longer fits the plan"});
  }
  for (Tracked* g : withdrawing) {
    if (g->rescind_requested) continue;
    g->rescind_requested = true;
    out.rescinds.push_back({g->goal.id, "withdrawn by the ground: " + *g->withdraw_reason});
  }
  // The end-of-mission activity gives way to a goal the plan now takes (nothing is lost by
  // stopping it).
  if (end_committed_ && !next_id.empty() && !safe_mode_) {
    out.rescinds.push_back({kEndActivityId, "a goal fits before the end of the mission"});
    end_committed_ = false;
  }

  // Projected timing, ETAs and resources.
  Plan plan;
  plan.made_at_s = now;
  plan.end = options_.home ? EndOfMission::kReturnHome : EndOfMission::kHold;
  plan.score = best.value;
  plan.end_s = best.end_time_s;
  plan.iterations = summary.iterations;
  std::vector<TimelineSample> energy_projection{{now, energy_now_wh}};
  std::vector<TimelineSample> storage_projection;
  std::vector<std::pair<MissionTime, double>> storage_additions;
  std::vector<PositionSample> track{{now, state_->position}};
  double extra_wh = 0;
  int prev = kRouteStartNode;
  for (std::size_t i = 0; i < best.visits.size(); ++i) {
    const int v = best.visits[i];
    Tracked& g = *Find(p.nodes[v].id);
    PlannedObservation po;
    po.goal_id = g.goal.id;
    po.arrival_s = best.service_start_s[i];
    po.depart_s = po.arrival_s + p.nodes[v].service_s;
    extra_wh +=
        expected_travel_wh[static_cast<std::size_t>(prev) * n + v] + p.nodes[v].service_energy_wh;
    po.energy_after_wh = energy_now_wh - hold_w * (po.depart_s - now) / 3600.0 - extra_wh;
    energy_projection.push_back({po.arrival_s, po.energy_after_wh});
    storage_additions.emplace_back(po.arrival_s, p.nodes[v].storage_bytes);
    track.push_back({po.arrival_s, g.goal.target});
    if (g.eta_s && std::abs(*g.eta_s - po.arrival_s) > options_.eta_revision_threshold_s) {
      out.eta_revisions.push_back({now, g.goal.id, *g.eta_s, po.arrival_s});
    }
    if (!g.eta_s || std::abs(*g.eta_s - po.arrival_s) > options_.eta_revision_threshold_s) {
      g.eta_s = po.arrival_s;
    }
    plan.observations.push_back(po);
    prev = v;
  }
  extra_wh += expected_travel_wh[static_cast<std::size_t>(prev) * n + kRouteEndNode];
  if (options_.home) {
    // The return home, then holding there until the end.
    const double home_s = std::min(options_.mission_end_s, best.end_time_s);
    energy_projection.push_back(
        {home_s, energy_now_wh - hold_w * std::max(0.0, home_s - now) / 3600.0 - extra_wh});
  }
  plan.end_energy_wh = energy_now_wh - baseline_wh - extra_wh;
  energy_projection.push_back({options_.mission_end_s, plan.end_energy_wh});
  if (options_.home) track.push_back({best.end_time_s, *options_.home});
  ProjectStorage(now, std::move(storage_additions), &storage_projection, &plan.downlinks);
  energy_.SetProjection(std::move(energy_projection));
  storage_.SetProjection(std::move(storage_projection));
  position_.SetProjection(std::move(track));

  // One committed observation waits in the executive at a time, and none while a rescind is
  // still unanswered (a withdrawal's included): the executive runs them in commit order.
  bool committed_waiting = !withdrawing.empty();
  for (Tracked* g : candidates) {
    committed_waiting |= g->state == ObservationState::kCommitted && !g->started;
  }
  const bool due =
      !executing || (executing->eta_s && *executing->eta_s - now <= options_.commit_lead_s);
  // Commit the next observation when it comes up: nothing executing, or the executing one is due.
  if (!next_id.empty()) {
    Tracked& next = *Find(next_id);
    if (next.state == ObservationState::kPending && due && !committed_waiting) {
      Transition(next, ObservationState::kCommitted,
                 executing ? "next in the plan; the one before it is nearly done"
                           : "first in the plan; the vehicle is free",
                 now, &out);
      out.commits.push_back(ToActivity(next));
      end_reached_ = false;
    }
  } else if (!safe_mode_ && !end_committed_ && !end_reached_ && due && !committed_waiting) {
    // Nothing more to observe: every plan ends with the return home (or the end-of-mission
    // hold), flown like any other activity.
    out.commits.push_back(EndActivity(now, options_.home.has_value(), state_->position));
    end_committed_ = true;
  }

  out.plan_changed = out.plan_changed || order != plan_order_;
  plan_order_ = std::move(order);
  last_problem_ = std::move(p);
  last_visits_ = best.visits;
  plan.planning_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall_start)
          .count();
  plan_ = std::move(plan);
  return out;
}

}  // namespace aeroasis
