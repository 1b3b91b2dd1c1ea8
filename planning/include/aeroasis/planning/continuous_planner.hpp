#pragma once
// The continuous planner, in the manner of CASPER for the aerobot (the AerOASIS paper's Figure 5):
// each Step processes the executive's updates, rebuilds the routing problem from the current state
// and wind, repairs the previous plan (shedding the goals that no longer fit, lowest value per cost
// first) and improves it (adding goals, reordering to cut traverse time, swapping for value), keeps
// the best plan, commits the next observation to the executive as it comes up and rescinds a
// committed one that no longer fits. Observations follow Figure 6's lifecycle, and every transition
// is reported with its reason.
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/downlink_window.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/exec/messages.hpp"
#include "aeroasis/planning/goal.hpp"
#include "aeroasis/planning/route_problem.hpp"
#include "aeroasis/planning/timeline.hpp"
#include "aeroasis/planning/wind_outlook.hpp"
#include "aeroasis/vehicle/profile.hpp"

namespace aeroasis {

// Ranges, units and descriptions of the tunables: Parameters() (continuous_planner.cpp).
struct PlannerOptions {
  double mission_end_s = 3600;  // every activity done, and the vehicle home, by then
  // Where every plan ends: a return-home activity to `home`, or, with none, an end-of-mission
  // hold where the last observation leaves the vehicle.
  std::optional<GeoPoint> home;
  double home_tolerance_m = 60;           // the return home ends this close
  double airspeed_mps = 0;                // commanded on traverses; 0: the profile's cruise
  double altitude_m = 0;                  // for air density and the power model
  double energy_reserve_fraction = 0.15;  // of battery capacity; never crossed
  // Plans also keep this share of the baseline (holding until the end) above the
  // reserve, for the power model's error; shrinks as the mission nears its end.
  double energy_margin_fraction = 0.25;
  // Hysteresis: a goal enters the plan only when the plan keeps this much slack beyond every
  // constraint (energy of the battery capacity, time); once in, it stays
  // while it fits at all. So one wind estimate's noise does not add and drop it in turn.
  double add_margin_energy_fraction = 0.02;
  double add_margin_s = 120;
  // And at least this share of the time left (a slow vehicle's long legs vary more).
  double add_margin_time_fraction = 0.05;
  // A plan that drops a goal still fitting must be worth this much more (of value).
  double swap_margin_fraction = 0.2;
  // The planner plans with the wind estimate averaged over this long (legs take
  // minutes; a gust does not change their cost).
  double wind_smoothing_s = 600;
  // Energy is budgeted for winds this much stronger or weaker than the estimate,
  // whichever makes a leg longer; times and the projected timeline use the estimate itself.
  double wind_uncertainty_fraction = 0.3;
  // Holding station is costed at its mean power over the winds met: propulsion grows with the
  // cube of the airspeed, so gusts cost more than the mean wind's power. Before any estimate the
  // forecast uplinked before launch stands in: its mean speed (0: none) and its spread about
  // that mean (gusts and the spatial variation), weighted as forecast_weight_s of estimates,
  // blended with every estimate since (one each wind_sample_interval_s: the executive's state
  // reports).
  double forecast_wind_speed_mps = 0;
  double forecast_wind_stddev_mps = 0;
  double forecast_weight_s = 300;
  double wind_sample_interval_s = 1;
  // Safe mode is entered once the reserve has been out of reach this long, and left once the
  // plan with no goal has kept safe_mode_exit_margin_fraction of the baseline spare above the
  // reserve this long (the winds eased): the band between the two keeps it from toggling.
  double safe_mode_confirm_s = 90;
  double safe_mode_exit_margin_fraction = 0.25;
  // A vehicle that can land and power down (the field aerobot, not a Titan balloon) lands where
  // it is once its charge falls to the reserve plus land_margin_fraction of the battery
  // capacity: holding station in winds stronger than any estimate must not cross the reserve.
  // The mission ends there; after the return home, at home.
  bool land_on_reserve = false;
  double land_margin_fraction = 0.01;
  // Camera frames the mission takes whatever the plan (navigation, survey imaging);
  // their capture energy is part of the baseline load.
  double routine_capture_rate_hz = 0;
  double storage_capacity_bytes = 2e9;
  // A low-altitude survey descends this far below `altitude_m` over its site, holds there for
  // the goal's duration imaging every survey_capture_interval_s, and climbs back: the descent and
  // climb, at the profile's climb rate, are part of its time and energy.
  double survey_descent_m = 0;
  double survey_capture_interval_s = 20;
  std::vector<DownlinkWindow> downlink_windows;  // empty the storage timeline as they pass
  // Commit the next observation once the one before it is due within this long (or nothing is
  // executing): late enough to keep the choice open, early enough that the vehicle never idles.
  double commit_lead_s = 60;
  double eta_revision_threshold_s = 5;  // report an ETA change larger than this
  // Bounded work per Step (the optimizer's budgets).
  int iterations_per_step = 3000;
  int stagnant_iterations = 25;
  double time_budget_s = 0.25;
  std::uint64_t seed = 1;

  static const ParameterTable<PlannerOptions>& Parameters();
  Status Validate(std::string_view source = "planner") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

enum class ObservationState {
  kRequested,  // known, not in the plan
  kPending,    // in the plan, awaiting execution
  kCommitted,  // sent to the executive
  kExecuted,   // achieved
  kFailed,     // the executive could not achieve it
  kWithdrawn,  // taken back by the ground before it started
};
const char* ObservationStateName(ObservationState state);

struct ObservationTransition {
  MissionTime t = 0;
  std::string goal_id;
  ObservationState from = ObservationState::kRequested;
  ObservationState to = ObservationState::kRequested;
  std::string reason;
};

struct EtaRevision {
  MissionTime t = 0;
  std::string goal_id;
  double old_eta_s = 0;
  double new_eta_s = 0;
};

// One observation of the current plan with its projected timing and resources.
struct PlannedObservation {
  std::string goal_id;
  MissionTime arrival_s = 0;  // reaching the target (service start, after any wait)
  MissionTime depart_s = 0;
  double energy_after_wh = 0;  // battery energy projected after it
};

// A downlink activity of the plan: a window ahead and what the projected storage sends in it.
struct PlannedDownlink {
  MissionTime start_s = 0;
  MissionTime end_s = 0;
  double projected_bytes = 0;  // drained from storage by the plan's projection
};

// How every plan ends.
enum class EndOfMission {
  kReturnHome,  // a traverse to PlannerOptions::home, then holding station there
  kHold,        // an end-of-mission hold where the vehicle is (no home to return to)
};
const char* EndOfMissionName(EndOfMission end);

struct Plan {
  MissionTime made_at_s = 0;
  EndOfMission end = EndOfMission::kReturnHome;
  double end_energy_wh = 0;                      // battery energy projected at mission end
  std::vector<PlannedObservation> observations;  // in execution order
  std::vector<PlannedDownlink> downlinks;        // the windows still ahead, in time order
  double score = 0;                              // value of the goals in the plan
  MissionTime end_s = 0;                         // arrival home (or at the last target)
  double planning_ms = 0;  // compute time of the Step that made it (for reporting only)
  int iterations = 0;
};

// A requested goal the plan leaves out, and why, with the numbers of the binding constraint
// (put in the plan where it costs least).
struct Unscheduled {
  std::string goal_id;
  std::string resource;  // "energy", "time", "window", "storage", "margin", "sondes", "value"
  double short_by = 0;   // how much more of the resource it needs, in `unit`
  std::string unit;
  std::string reason;  // the sentence, numbers included
};

// Entered when even the plan with no goal at all would cross the energy reserve (a fault, or a
// model error larger than the margin): every goal is shed, the vehicle flies home when the
// battery still reaches it, else holds where it is (the least-power hold), until the end.
struct SafeModeEntry {
  MissionTime t = 0;
  std::string reason;
  double energy_wh = 0;  // battery energy now
  double needed_wh = 0;  // what the empty plan needs to the end, the reserve included
  std::string activity;  // "return-home", "hold" or "land"
  std::string fault;     // what went wrong, for the fault event
};

// Left when the plan with no goal keeps the exit margin above the reserve again (the winds that
// cost more than planned eased): the shed goals are planned again.
struct SafeModeExit {
  MissionTime t = 0;
  std::string reason;
  double energy_wh = 0;  // battery energy now
  double needed_wh = 0;  // what the empty plan needs to the end, the reserve and margin included
};

struct PlannerOutput {
  std::vector<CommittedActivity> commits;
  std::vector<RescindRequest> rescinds;
  // Started observations that can no longer be achieved: the executive stops them.
  std::vector<AbortRequest> aborts;
  std::vector<ObservationTransition> transitions;
  std::vector<EtaRevision> eta_revisions;
  // Requested goals left out whose reason changed since the last Step.
  std::vector<Unscheduled> unscheduled;
  std::optional<SafeModeEntry> safe_mode;  // entered in this Step: abort everything, then commit
  std::optional<SafeModeExit> safe_mode_exit;  // left in this Step: goals are planned again
  bool plan_changed = false;
};

// What the planner counts over a mission.
struct PlannerMetrics {
  // The most times any one goal went back from the plan (pending or committed) to requested.
  int max_goal_replan_flips = 0;
  std::string most_flipped_goal;
  // Mission time with an empty plan while some goal was requested.
  double idle_s_with_requested_goals = 0;
  bool safe_mode = false;  // entered at least once
  int safe_mode_exits = 0;
};

class ContinuousPlanner {
 public:
  ContinuousPlanner(const VehicleProfile& profile, const LocalFrame& frame, PlannerOptions options);

  // A new goal (uplinked or onboard) enters as requested. Rejected: invalid values or a repeated
  // id.
  Status AddGoal(ObservationGoal goal, MissionTime now);
  // The ground takes a goal back. Requested or pending: withdrawn now. Committed, not started:
  // the next Step asks the executive to rescind it and it is withdrawn when the rescind is
  // honoured (refused: it executes after all, and a transition says why). Errors: an unknown id,
  // or a goal already started, executed, failed or withdrawn.
  Status WithdrawGoal(const std::string& goal_id, MissionTime now, const std::string& reason);
  // State updates, activity status and rescind replies from the executive.
  void ProcessMessage(const ExecutiveMessage& message);
  // Data sent to the ground (and acknowledged) frees storage.
  void RecordDownlink(MissionTime t, double bytes);
  // One pass of the Figure 5 loop at mission time `now`.
  PlannerOutput Step(MissionTime now);
  // From now on, plan in these winds rather than the executive's estimate (the oracle baseline);
  // `outlook` must outlive the planner. Null: back to the estimate.
  void SetWindOutlook(const WindOutlook* outlook) { outlook_ = outlook; }

  // The activity that executes a goal, as Step would commit it (a static plan flown open-loop
  // commits its whole route at once), or, for kEndActivityId, the end of the current plan;
  // nullopt for an unknown id.
  std::optional<CommittedActivity> ActivityFor(const std::string& goal_id) const;

  const Plan& plan() const { return plan_; }
  std::optional<ObservationState> StateOf(const std::string& goal_id) const;
  const std::vector<ObservationTransition>& history() const { return history_; }
  const ResourceTimeline& energy() const { return energy_; }
  const ResourceTimeline& storage() const { return storage_; }
  const StateTimeline& position() const { return position_; }
  const std::vector<ObservationGoal>& goals() const { return goal_list_; }
  PlannerMetrics metrics() const;
  // The id of the end-of-mission activity (return home or hold) in commits and statuses.
  static constexpr const char* kEndActivityId = "end-of-mission";
  // The routing problem the last Step optimized, and its plan as route visits (for independent
  // feasibility checks).
  const RouteProblem& last_problem() const { return last_problem_; }
  const std::vector<int>& last_visits() const { return last_visits_; }
  const PlannerOptions& options() const { return options_; }

 private:
  struct Tracked {
    ObservationGoal goal;
    ObservationState state = ObservationState::kRequested;
    bool started = false;  // the executive began it: it cannot be rescinded any more
    bool rescind_requested = false;
    bool abort_requested = false;
    std::optional<std::string> withdraw_reason;  // the ground asked for it back
    std::optional<double> eta_s;
  };
  void Transition(Tracked& g, ObservationState to, std::string reason, MissionTime t,
                  PlannerOutput* out);
  Tracked* Find(const std::string& id);
  CommittedActivity ToActivity(const Tracked& g) const;
  // The end-of-mission activity from here: the traverse home, or a hold here until the end.
  CommittedActivity EndActivity(MissionTime now, bool home, const GeoPoint& here) const;
  // Why a requested goal is not in `visits`, from its cheapest insertion (problem `p`, and `tight`
  // with the addition margins).
  Unscheduled Explain(const RouteProblem& p, const RouteProblem& tight,
                      const std::vector<int>& visits, int node) const;
  // Safe mode: sheds every goal and commits the safe activity.
  // Holding station's mean power over the forecast's winds (before any estimate).
  double ForecastHoldPowerW() const;
  // Safe mode's common part: every pending goal back to requested and every committed one failed
  // (with `why`), the plan emptied, and `end` committed as the last activity.
  void ShedEverythingFor(const SafeModeEntry& entry, const std::string& why,
                         const CommittedActivity& end, MissionTime now, PlannerOutput* out);
  void Land(MissionTime now, PlannerOutput* out);
  void EnterSafeMode(MissionTime now, double energy_wh, double needed_wh, double home_wh,
                     double hold_w, PlannerOutput* out);
  // Safe mode's checks for this Step: entered once the plan with no goal has crossed the reserve
  // for safe_mode_confirm_s, left once it has kept the exit margin as long.
  void CheckSafeMode(MissionTime now, double energy_wh, double spare_wh, double needed_wh,
                     double exit_margin_wh, double home_wh, double hold_w, PlannerOutput* out);
  // The time at the target and the energy of an observation itself (not its traverse).
  struct ServiceCost {
    double duration_s = 0;
    double energy_wh = 0;
  };
  ServiceCost CostOf(const ObservationGoal& goal) const;
  // Storage over time for observations adding data at the given times, drained by the downlink
  // windows; the samples are appended to `samples` and the bytes each window ahead drains to
  // `downlinks`, when given; the peak level is returned.
  double ProjectStorage(MissionTime now, std::vector<std::pair<MissionTime, double>> additions,
                        std::vector<TimelineSample>* samples,
                        std::vector<PlannedDownlink>* downlinks = nullptr) const;

  VehicleProfile profile_;
  LocalFrame frame_;
  PlannerOptions options_;
  std::map<std::string, Tracked> goals_;
  std::vector<ObservationGoal> goal_list_;
  std::vector<ObservationTransition> history_;
  std::vector<ObservationTransition> pending_transitions_;  // from messages, reported next Step
  std::optional<VehicleStateUpdate> state_;
  Eigen::Vector2d wind_en_mps_ = Eigen::Vector2d::Zero();
  const WindOutlook* outlook_ = nullptr;
  double storage_used_bytes_ = 0;
  Plan plan_;
  std::vector<std::string> plan_order_;  // goal ids of the plan, the warm start of the next Step
  RouteProblem last_problem_;
  std::vector<int> last_visits_;
  ResourceTimeline energy_;
  ResourceTimeline storage_;
  StateTimeline position_;
  int step_count_ = 0;
  std::optional<MissionTime> last_wind_t_;
  double hold_power_sum_w_ = 0;  // holding station in every wind estimate, for its mean power
  long wind_samples_ = 0;
  std::map<std::string, int> flips_;                     // back to requested from the plan, by goal
  std::map<std::string, std::string> last_unscheduled_;  // the reported reason's resource, by goal
  std::optional<MissionTime> last_step_t_;
  double idle_s_ = 0;
  bool safe_mode_ = false;
  std::optional<MissionTime> reserve_unreachable_since_;
  std::optional<MissionTime> reserve_regained_since_;  // in safe mode: the exit margin kept since
  int safe_mode_exits_ = 0;
  bool landed_ = false;                                      // the mission is over
  std::optional<MissionTime> executing_unachievable_since_;  // the goal being flown to
  bool end_committed_ = false;  // the end-of-mission activity is with the executive
  bool end_reached_ = false;    // it completed and no goal has been flown since
};

}  // namespace aeroasis
