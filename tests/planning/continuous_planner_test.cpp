#include "aeroasis/planning/continuous_planner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <tuple>

#include "aeroasis/planning/route_problem.hpp"

namespace aeroasis {
namespace {

const GeoPoint kOrigin{34.6, -117.38, 850.0};

class PlannerTest : public ::testing::Test {
 protected:
  PlannerTest() : frame_(kOrigin) {}

  void MakePlanner(double mission_end_s, bool return_home = true,
                   const std::function<void(PlannerOptions&)>& tune = nullptr) {
    PlannerOptions o;
    o.mission_end_s = mission_end_s;
    if (return_home) o.home = GeoPoint{kOrigin.lat_deg, kOrigin.lon_deg, 0.0};
    o.altitude_m = 1050;
    o.seed = 11;
    if (tune) tune(o);
    planner_.emplace(VehicleProfile::JplFieldAerobot(), frame_, o);
  }
  GeoPoint At(double east_m, double north_m) const {
    const GeoPoint g = frame_.ToGeo({east_m, north_m, 0});
    return {g.lat_deg, g.lon_deg, 0.0};
  }
  void AddGoal(const std::string& id, double east_m, double north_m, double priority) {
    ObservationGoal g;
    g.id = id;
    g.target = At(east_m, north_m);
    g.priority = priority;
    g.tolerance_m = 30;
    ASSERT_TRUE(planner_->AddGoal(g, now_));
  }
  void State(double east_m, double north_m, Eigen::Vector2d wind, double soc = 1.0) {
    VehicleStateUpdate u;
    u.t = now_;
    const GeoPoint g = frame_.ToGeo({east_m, north_m, 200});
    u.position = g;
    u.wind_en_mps = wind;
    u.battery_soc = soc;
    planner_->ProcessMessage(u);
  }
  void Status(const std::string& id, ActivityState state) {
    ActivityStatus s;
    s.t = now_;
    s.id = id;
    s.observation_id = id;
    s.state = state;
    s.reason = state == ActivityState::kCompleted ? "captured within tolerance" : "test";
    planner_->ProcessMessage(s);
  }
  ObservationState StateOf(const std::string& id) const { return *planner_->StateOf(id); }
  std::vector<std::string> Planned() const {
    std::vector<std::string> ids;
    for (const auto& o : planner_->plan().observations) ids.push_back(o.goal_id);
    return ids;
  }
  // Every plan must pass the independent route check and keep the energy reserve.
  void ExpectPlanFeasible() const {
    auto eval = EvaluateRoute(planner_->last_problem(), planner_->last_visits());
    EXPECT_TRUE(eval) << eval.error().message;
    EXPECT_FALSE(planner_->energy().FirstViolation());
    EXPECT_FALSE(planner_->storage().FirstViolation());
  }

  // "east" is committed first; then a far more valuable goal appears the other way with a closing
  // window, so the plan wants it first and asks for "east" back.
  PlannerOutput CommitEastThenAddUrgentWest() {
    MakePlanner(1800);
    AddGoal("east", 1500, 0, 2);
    State(0, 0, {0, 0});
    planner_->Step(now_);
    EXPECT_EQ(StateOf("east"), ObservationState::kCommitted);
    ObservationGoal urgent;
    urgent.id = "west-urgent";
    urgent.target = At(-600, 0);
    urgent.priority = 50;
    urgent.window_close_s = 150;
    EXPECT_TRUE(planner_->AddGoal(urgent, now_));
    now_ = 2;
    PlannerOutput out = planner_->Step(now_);
    EXPECT_EQ(out.rescinds.size(), 1u);
    if (!out.rescinds.empty()) {
      EXPECT_EQ(out.rescinds[0].id, "east");
    }
    return out;
  }

  LocalFrame frame_;
  std::optional<ContinuousPlanner> planner_;
  MissionTime now_ = 0;
};

TEST_F(PlannerTest, LifecycleRunsRequestedPendingCommittedExecuted) {
  MakePlanner(1800);
  AddGoal("a", 1000, 0, 3);
  AddGoal("b", 1000, 800, 2);
  State(0, 0, {0, 0});
  PlannerOutput out = planner_->Step(now_);
  EXPECT_EQ(StateOf("a"), ObservationState::kCommitted);
  EXPECT_EQ(StateOf("b"), ObservationState::kPending);
  ASSERT_EQ(out.commits.size(), 1u);
  EXPECT_EQ(out.commits[0].id, "a");
  EXPECT_EQ(out.commits[0].kind, ActivityKind::kImage);
  ExpectPlanFeasible();
  Status("a", ActivityState::kStarted);
  now_ = 125;
  State(1000, 0, {0, 0});
  Status("a", ActivityState::kCompleted);
  out = planner_->Step(now_);
  EXPECT_EQ(StateOf("a"), ObservationState::kExecuted);
  EXPECT_EQ(StateOf("b"), ObservationState::kCommitted);
  // Every transition is an event with its reason, in order.
  std::vector<std::pair<ObservationState, ObservationState>> seen;
  for (const auto& t : planner_->history()) {
    if (t.goal_id != "a") continue;
    EXPECT_FALSE(t.reason.empty());
    seen.emplace_back(t.from, t.to);
  }
  const std::vector<std::pair<ObservationState, ObservationState>> expected = {
      {ObservationState::kRequested, ObservationState::kRequested},
      {ObservationState::kRequested, ObservationState::kPending},
      {ObservationState::kPending, ObservationState::kCommitted},
      {ObservationState::kCommitted, ObservationState::kExecuted}};
  EXPECT_EQ(seen, expected);
}

TEST_F(PlannerTest, RescindsACommittedGoalThatNoLongerComesFirstAndReturnsItToRequested) {
  PlannerOutput out = CommitEastThenAddUrgentWest();
  if (HasFailure()) return;
  EXPECT_EQ(StateOf("east"), ObservationState::kCommitted);  // until the executive answers
  planner_->ProcessMessage(RescindReply{now_, "east", true, "not started"});
  EXPECT_EQ(StateOf("east"), ObservationState::kRequested);
  out = planner_->Step(now_);
  EXPECT_EQ(StateOf("west-urgent"), ObservationState::kCommitted);
  EXPECT_EQ(StateOf("east"), ObservationState::kPending);
  ExpectPlanFeasible();
}

TEST_F(PlannerTest, ARefusedRescindKeepsTheGoalCommittedUntilExecuted) {
  PlannerOutput out = CommitEastThenAddUrgentWest();
  if (HasFailure()) return;
  planner_->ProcessMessage(RescindReply{now_, "east", false, "already started at t=1.0 s"});
  EXPECT_EQ(StateOf("east"), ObservationState::kCommitted);
  now_ = 3;
  out = planner_->Step(now_);
  for (const auto& r : out.rescinds) ADD_FAILURE() << "rescind of " << r.id << ": " << r.reason;
  ASSERT_FALSE(planner_->plan().observations.empty());
  EXPECT_EQ(planner_->plan().observations.front().goal_id, "east");
  ExpectPlanFeasible();
  now_ = 190;
  Status("east", ActivityState::kCompleted);
  planner_->Step(now_);
  EXPECT_EQ(StateOf("east"), ObservationState::kExecuted);
}

// Three goals in a line 1.8-2.2 km east, the route free to end at the last: in calm air all three
// fit before the mission ends; a 3 m/s headwind on the way out makes the trip too long for all of
// them, and a tailwind makes room again.
TEST_F(PlannerTest, HeadwindShedsTheLowestPriorityGoalAndTailwindAddsItBack) {
  // Each state update stands for a settled estimate of a new wind: no smoothing.
  MakePlanner(420, false, [](PlannerOptions& o) { o.wind_smoothing_s = 0; });
  AddGoal("high", 1800, 0, 5);
  AddGoal("mid", 2000, 0, 3);
  AddGoal("low", 2200, 0, 1);
  State(0, 0, {0, 0});
  planner_->Step(now_);
  ASSERT_EQ(Planned().size(), 3u) << "all fit in calm air";
  ExpectPlanFeasible();
  ASSERT_EQ(StateOf("high"), ObservationState::kCommitted);
  Status("high", ActivityState::kStarted);
  now_ = 1;
  State(8, 0, {-3.0, 0});  // a 3 m/s wind from the east
  PlannerOutput out = planner_->Step(now_);
  ExpectPlanFeasible();
  EXPECT_EQ(StateOf("low"), ObservationState::kRequested);
  EXPECT_NE(StateOf("high"), ObservationState::kRequested);
  EXPECT_NE(StateOf("mid"), ObservationState::kRequested);
  const auto shed = std::find_if(out.transitions.begin(), out.transitions.end(),
                                 [](const auto& t) { return t.goal_id == "low"; });
  ASSERT_NE(shed, out.transitions.end());
  EXPECT_EQ(shed->from, ObservationState::kPending);
  EXPECT_NE(shed->reason.find("repair"), std::string::npos) << shed->reason;
  EXPECT_FALSE(out.eta_revisions.empty()) << "the headwind pushes the ETAs back";
  // The wind turns: a tailwind out frees time, and the reserve goal comes back.
  now_ = 2;
  State(16, 0, {3.0, 0});
  out = planner_->Step(now_);
  ExpectPlanFeasible();
  EXPECT_EQ(StateOf("low"), ObservationState::kPending);
}

// Winds the planner is told: a headwind on every leg flown east, calm on the others, and one
// speed wherever it holds.
class EastHeadwindOutlook final : public WindOutlook {
 public:
  explicit EastHeadwindOutlook(double hold_speed_mps) : hold_speed_mps_(hold_speed_mps) {}
  Eigen::Vector2d LegWindEnMps(const Eigen::Vector2d& from, const Eigen::Vector2d& to, MissionTime,
                               MissionTime) const override {
    return to.x() > from.x() ? Eigen::Vector2d(-8, 0) : Eigen::Vector2d(0, 0);
  }
  std::vector<double> HoldWindSpeedsMps(const std::vector<Eigen::Vector2d>& places, MissionTime,
                                        MissionTime) const override {
    return std::vector<double>(places.size(), hold_speed_mps_);
  }

 private:
  double hold_speed_mps_;
};

TEST_F(PlannerTest, WithAWindOutlookEachLegIsCostedInItsOwnWindAndHoldingInTheWindsAhead) {
  // Only one of two goals 3.6 km apart fits in 420 s: in the calm the estimate gives, the one
  // worth more (east).
  const auto plan_with = [&](const WindOutlook* outlook) {
    now_ = 0;
    MakePlanner(420, false);
    planner_->SetWindOutlook(outlook);
    AddGoal("east", 1800, 0, 5);
    AddGoal("west", -1800, 0, 3);
    State(0, 0, {0, 0});
    planner_->Step(now_);
    ExpectPlanFeasible();
    return Planned();
  };
  EXPECT_EQ(plan_with(nullptr), std::vector<std::string>{"east"});
  // Told of an 8 m/s headwind on the legs east (2 m/s over the ground: 900 s to get there), the
  // plan takes the goal west, which the calm along its own leg lets it reach.
  const EastHeadwindOutlook calm_hold(0);
  EXPECT_EQ(plan_with(&calm_hold), std::vector<std::string>{"west"});
  const double calm_end_wh = planner_->energy().projected().back().value;
  // Holding in 8 m/s winds costs more than holding in calm: the same plan ends with less.
  const EastHeadwindOutlook windy_hold(8);
  EXPECT_EQ(plan_with(&windy_hold), std::vector<std::string>{"west"});
  EXPECT_LT(planner_->energy().projected().back().value, calm_end_wh - 1.0);
}

TEST_F(PlannerTest, NeverPlansPastTheEnergyReserve) {
  MakePlanner(3000, true);
  for (int i = 0; i < 30; ++i) {
    const double a = i * 2.4;
    AddGoal("g" + std::to_string(i), 300 + 80.0 * i * std::cos(a), 80.0 * i * std::sin(a),
            1 + i % 5);
  }
  std::size_t previous = 1000;
  for (double soc : {1.0, 0.6, 0.45, 0.4}) {
    now_ += 1;
    State(0, 0, {2.0, -1.0}, soc);
    planner_->Step(now_);
    ExpectPlanFeasible();
    ASSERT_FALSE(planner_->energy().projected().empty());
    EXPECT_GE(planner_->energy().projected().back().value, planner_->energy().limit() - 1e-6);
    EXPECT_LE(planner_->plan().observations.size(), previous) << "less energy, no more goals";
    previous = planner_->plan().observations.size();
  }
  // With too little left even to hold station until the end, nothing is planned and the projected
  // energy timeline shows the conflict instead of hiding it.
  now_ += 1;
  State(0, 0, {2.0, -1.0}, 0.25);
  planner_->Step(now_);
  EXPECT_TRUE(planner_->plan().observations.empty());
  EXPECT_TRUE(planner_->energy().FirstViolation());
}

TEST_F(PlannerTest, RespectsTimeWindowsAndTheMissionEnd) {
  MakePlanner(900);
  ObservationGoal early;
  early.id = "too-late-already";
  early.target = At(3000, 0);
  early.priority = 10;
  early.window_close_s = 100;  // 3 km away: unreachable by then
  ASSERT_TRUE(planner_->AddGoal(early, now_));
  ObservationGoal later;
  later.id = "after-noon";
  later.target = At(400, 0);
  later.priority = 1;
  later.window_open_s = 300;
  ASSERT_TRUE(planner_->AddGoal(later, now_));
  AddGoal("beyond-end", 9000, 0, 20);  // cannot get there and back before the end
  State(0, 0, {0, 0});
  planner_->Step(now_);
  ExpectPlanFeasible();
  EXPECT_EQ(Planned(), std::vector<std::string>{"after-noon"});
  ASSERT_EQ(planner_->plan().observations.size(), 1u);
  EXPECT_GE(planner_->plan().observations[0].arrival_s, 300.0);
  EXPECT_LE(planner_->plan().end_s, 900.0);
}

TEST_F(PlannerTest, RejectsInvalidAndDuplicateGoals) {
  MakePlanner(900);
  AddGoal("a", 100, 0, 1);
  ObservationGoal dup;
  dup.id = "a";
  dup.target = At(0, 0);
  EXPECT_FALSE(planner_->AddGoal(dup, 0));
  ObservationGoal bad;
  bad.id = "nan";
  bad.target = {std::nan(""), 0, 0};
  auto s = planner_->AddGoal(bad, 0);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("lat_deg"), std::string::npos) << s.error().message;
}

TEST_F(PlannerTest, IsDeterministicForASeed) {
  std::vector<std::string> first;
  for (int run = 0; run < 2; ++run) {
    MakePlanner(2400);
    for (int i = 0; i < 25; ++i)
      AddGoal("g" + std::to_string(i), 150.0 * (i % 7) - 300, 170.0 * (i / 7) - 200,
              1 + (i * 7) % 5);
    State(0, 0, {1.5, 0.5});
    planner_->Step(0);
    if (run == 0)
      first = Planned();
    else
      EXPECT_EQ(Planned(), first);
  }
}

}  // namespace
}  // namespace aeroasis

namespace aeroasis {
namespace {

// Five 40 MB observations along a line east, 100 MB of storage: without a downlink only two fit;
// a pass that drains 1 MB/s between them makes room for more, and the projected storage never
// overflows, including before the pass has drained what came first.
TEST_F(PlannerTest, DownlinkWindowsEmptyStorageAndMakeRoomForMoreObservations) {
  const auto run = [&](std::vector<DownlinkWindow> windows) {
    PlannerOptions o;
    o.mission_end_s = 3000;
    o.altitude_m = 1050;
    o.storage_capacity_bytes = 100e6;
    o.downlink_windows = std::move(windows);
    planner_.emplace(VehicleProfile::JplFieldAerobot(), frame_, o);
    for (int i = 0; i < 5; ++i) {
      ObservationGoal g;
      g.id = "obs" + std::to_string(i);
      g.target = At(400.0 * (i + 1), 0);
      g.priority = 1;
      g.storage_bytes = 40e6;
      EXPECT_TRUE(planner_->AddGoal(g, 0));
    }
    State(0, 0, {0, 0});
    planner_->Step(0);
    ExpectPlanFeasible();
    return planner_->plan().observations.size();
  };
  EXPECT_EQ(run({}), 2u);
  const std::size_t with_pass = run({{120.0, 220.0, 1e6}});
  EXPECT_GE(with_pass, 4u);
  // The pass is a downlink activity of the plan, sending what the storage holds by then.
  ASSERT_EQ(planner_->plan().downlinks.size(), 1u);
  const PlannedDownlink& pass = planner_->plan().downlinks[0];
  EXPECT_DOUBLE_EQ(pass.start_s, 120.0);
  EXPECT_DOUBLE_EQ(pass.end_s, 220.0);
  EXPECT_GT(pass.projected_bytes, 40e6 - 1);
  EXPECT_LE(pass.projected_bytes, 100e6 + 1);
  ASSERT_FALSE(planner_->storage().projected().empty());
  for (const TimelineSample& s : planner_->storage().projected()) EXPECT_LE(s.value, 100e6 + 1);
  planner_->RecordDownlink(1.0, 40e6);  // an acknowledged pass frees what it sent
  EXPECT_DOUBLE_EQ(*planner_->storage().current(), 0.0);
}

TEST_F(PlannerTest, PlansALowAltitudeSurveyWithItsDescentAndClimbAndCommitsItAsASurvey) {
  PlannerOptions o;
  o.mission_end_s = 3600;
  o.altitude_m = 1050;
  o.survey_descent_m = 200;  // 100 s down and 100 s up at the field aerobot's 2 m/s
  o.seed = 11;
  planner_.emplace(VehicleProfile::JplFieldAerobot(), frame_, o);
  ObservationGoal g;
  g.id = "survey";
  g.kind = ObservationKind::kLowAltitudeSurvey;
  g.target = At(800, 0);
  g.tolerance_m = 40;
  g.priority = 5;
  g.duration_s = 60;
  ASSERT_TRUE(planner_->AddGoal(g, now_));
  State(0, 0, {0, 0});
  const PlannerOutput out = planner_->Step(now_);
  ASSERT_EQ(planner_->plan().observations.size(), 1u);
  const PlannedObservation& po = planner_->plan().observations[0];
  EXPECT_NEAR(po.depart_s - po.arrival_s, 60 + 2 * 100, 1e-6);
  ASSERT_EQ(out.commits.size(), 1u);
  const CommittedActivity& a = out.commits[0];
  EXPECT_EQ(a.kind, ActivityKind::kSurvey);
  EXPECT_DOUBLE_EQ(a.survey_altitude_m, 850);
  EXPECT_DOUBLE_EQ(a.cruise_altitude_m, 1050);
  EXPECT_DOUBLE_EQ(a.duration_s, 60);
  ExpectPlanFeasible();
}

TEST_F(PlannerTest, PlansNoMoreSondeDropsThanTheVehicleCarriesBestFirst) {
  MakePlanner(3600, false);
  for (const auto& [id, east, priority] :
       {std::tuple{"sonde-low", 300.0, 2.0}, std::tuple{"sonde-high", 600.0, 8.0},
        std::tuple{"sonde-mid", 900.0, 5.0}}) {
    ObservationGoal g;
    g.id = id;
    g.kind = ObservationKind::kSondeDrop;
    g.target = At(east, 0);
    g.tolerance_m = 30;
    g.priority = priority;
    ASSERT_TRUE(planner_->AddGoal(g, now_));
  }
  VehicleStateUpdate u;
  u.position = frame_.ToGeo({0, 0, 200});
  u.wind_en_mps = Eigen::Vector2d::Zero();
  u.sondes_remaining = 2;
  planner_->ProcessMessage(u);
  const PlannerOutput out = planner_->Step(now_);
  std::vector<std::string> planned = Planned();
  std::sort(planned.begin(), planned.end());
  EXPECT_EQ(planned, (std::vector<std::string>{"sonde-high", "sonde-mid"}));
  EXPECT_EQ(StateOf("sonde-low"), ObservationState::kRequested);
  for (const CommittedActivity& a : out.commits) EXPECT_EQ(a.kind, ActivityKind::kSondeRelease);
  // One sonde used: the lower of the two planned ones goes back to requested, saying why.
  Status(planner_->plan().observations[0].goal_id, ActivityState::kStarted);
  Status(planner_->plan().observations[0].goal_id, ActivityState::kCompleted);
  u.t = now_ = 100;
  u.sondes_remaining = 0;
  planner_->ProcessMessage(u);
  const PlannerOutput later = planner_->Step(now_);
  EXPECT_TRUE(Planned().empty());
  bool said_why = false;
  for (const ObservationTransition& tr : later.transitions) {
    said_why |= tr.to == ObservationState::kRequested &&
                tr.reason.find("no sonde left") != std::string::npos;
  }
  EXPECT_TRUE(said_why);
}

// The ground takes goals back (an uplinked withdrawal): a pending goal leaves the plan at once;
// a committed one is rescinded first; a started one cannot be withdrawn.
TEST_F(PlannerTest, AWithdrawnPendingGoalLeavesThePlanAndIsNeverPlannedAgain) {
  MakePlanner(1800);
  AddGoal("east", 1500, 0, 2);
  AddGoal("north", 0, 1500, 2);
  State(0, 0, {0, 0});
  planner_->Step(now_);
  const std::string pending = StateOf("east") == ObservationState::kPending ? "east" : "north";
  ASSERT_EQ(StateOf(pending), ObservationState::kPending);
  now_ = 5;
  ASSERT_TRUE(planner_->WithdrawGoal(pending, now_, "cloud cover"));
  EXPECT_EQ(StateOf(pending), ObservationState::kWithdrawn);
  const PlannerOutput out = planner_->Step(now_);
  bool reported = false;
  for (const ObservationTransition& tr : out.transitions) {
    reported |= tr.goal_id == pending && tr.to == ObservationState::kWithdrawn &&
                tr.reason.find("cloud cover") != std::string::npos;
  }
  EXPECT_TRUE(reported);
  const std::vector<std::string> planned = Planned();
  EXPECT_EQ(std::count(planned.begin(), planned.end(), pending), 0);
  EXPECT_FALSE(planner_->WithdrawGoal(pending, now_, "again"));
  EXPECT_FALSE(planner_->WithdrawGoal("no-such-goal", now_, "x"));
  ExpectPlanFeasible();
}

// "east" alone, committed at once.
class WithdrawalTest : public PlannerTest {
 protected:
  void CommitEast() {
    MakePlanner(1800);
    AddGoal("east", 1500, 0, 2);
    State(0, 0, {0, 0});
    planner_->Step(now_);
    ASSERT_EQ(StateOf("east"), ObservationState::kCommitted);
  }
};

TEST_F(WithdrawalTest, AWithdrawnCommittedGoalIsRescindedThenWithdrawn) {
  CommitEast();
  if (HasFatalFailure()) return;
  now_ = 2;
  ASSERT_TRUE(planner_->WithdrawGoal("east", now_, "not needed"));
  const PlannerOutput out = planner_->Step(now_);
  ASSERT_EQ(out.rescinds.size(), 1u);
  EXPECT_EQ(out.rescinds[0].id, "east");
  EXPECT_NE(out.rescinds[0].reason.find("withdrawn by the ground"), std::string::npos);
  EXPECT_TRUE(out.commits.empty());
  planner_->ProcessMessage(RescindReply{now_, "east", true, "not started"});
  EXPECT_EQ(StateOf("east"), ObservationState::kWithdrawn);
  planner_->Step(now_);
  EXPECT_TRUE(Planned().empty());
}

TEST_F(WithdrawalTest, AStartedGoalCannotBeWithdrawnAndARefusedRescindKeepsItCommitted) {
  CommitEast();
  if (HasFatalFailure()) return;
  ASSERT_TRUE(planner_->WithdrawGoal("east", now_, "not needed"));
  planner_->Step(now_);
  planner_->ProcessMessage(RescindReply{now_, "east", false, "already started at t=0.5 s"});
  EXPECT_EQ(StateOf("east"), ObservationState::kCommitted);
  auto refused = planner_->WithdrawGoal("east", now_, "again");
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("started"), std::string::npos) << refused.error().message;
  now_ = 3;
  planner_->Step(now_);
  ASSERT_FALSE(Planned().empty());
  EXPECT_EQ(Planned().front(), "east");
  ExpectPlanFeasible();
}

}  // namespace
}  // namespace aeroasis

namespace aeroasis {
namespace {

TEST_F(PlannerTest, EveryPlanEndsWithTheReturnHomeWhichGivesWayToANewGoal) {
  MakePlanner(1800);
  AddGoal("a", 800, 0, 3);
  State(0, 0, {0, 0});
  PlannerOutput out = planner_->Step(now_);
  ASSERT_EQ(out.commits.size(), 1u);
  EXPECT_EQ(planner_->plan().end, EndOfMission::kReturnHome);
  Status("a", ActivityState::kStarted);
  now_ = 100;
  State(800, 0, {0, 0});
  Status("a", ActivityState::kCompleted);
  out = planner_->Step(now_);
  // Nothing left to observe: the return home is committed, a traverse to home.
  ASSERT_EQ(out.commits.size(), 1u);
  EXPECT_EQ(out.commits[0].id, ContinuousPlanner::kEndActivityId);
  EXPECT_EQ(out.commits[0].kind, ActivityKind::kTraverse);
  EXPECT_TRUE(out.commits[0].interruptible);
  EXPECT_NEAR(out.commits[0].target.lat_deg, kOrigin.lat_deg, 1e-9);
  // A goal that fits arrives on the way home: the return home is rescinded, the goal committed.
  now_ = 110;
  AddGoal("b", 400, 300, 2);
  out = planner_->Step(now_);
  ASSERT_EQ(out.rescinds.size(), 1u);
  EXPECT_EQ(out.rescinds[0].id, ContinuousPlanner::kEndActivityId);
  ASSERT_EQ(out.commits.size(), 1u);
  EXPECT_EQ(out.commits[0].id, "b");
  ExpectPlanFeasible();
}

TEST_F(PlannerTest, AGoalThatDoesNotFitSaysWhichResourceAndByHowMuchAndIdleTimeIsCounted) {
  MakePlanner(900);
  AddGoal("beyond-reach", 9000, 0, 5);  // 18 km there and back at 8 m/s: about 2250 s
  State(0, 0, {0, 0});
  PlannerOutput out = planner_->Step(now_);
  ASSERT_EQ(out.unscheduled.size(), 1u);
  const Unscheduled& u = out.unscheduled[0];
  EXPECT_EQ(u.goal_id, "beyond-reach");
  EXPECT_EQ(u.resource, "time");  // it would be reached after the mission's end
  EXPECT_GT(u.short_by, 100);
  EXPECT_NE(u.reason.find(" s "), std::string::npos) << u.reason;
  // Reported once while the reason stays the same; the empty plan's minutes are counted.
  now_ = 120;
  State(0, 0, {0, 0});
  out = planner_->Step(now_);
  EXPECT_TRUE(out.unscheduled.empty());
  EXPECT_DOUBLE_EQ(planner_->metrics().idle_s_with_requested_goals, 120);
  EXPECT_EQ(planner_->metrics().max_goal_replan_flips, 0);
}

TEST_F(PlannerTest, EntersSafeModeWhenEvenGoingHomeCrossesTheReserveAndShedsEveryGoal) {
  MakePlanner(3000, true, [](PlannerOptions& o) { o.safe_mode_confirm_s = 20; });
  AddGoal("a", 1500, 0, 3);
  AddGoal("b", 1500, 800, 2);
  State(0, 0, {3, 0});
  planner_->Step(now_);
  const bool a_first = StateOf("a") == ObservationState::kCommitted;
  const std::string first = a_first ? "a" : "b", second = a_first ? "b" : "a";
  ASSERT_EQ(StateOf(first), ObservationState::kCommitted);
  ASSERT_EQ(StateOf(second), ObservationState::kPending);
  // A cell fails: 20 % left, holding 50 minutes needs more than that above the 15 % reserve.
  now_ = 10;
  State(0, 0, {3, 0}, 0.2);
  PlannerOutput out = planner_->Step(now_);
  EXPECT_FALSE(out.safe_mode) << "confirmed over safe_mode_confirm_s first";
  now_ = 30;
  State(0, 0, {3, 0}, 0.2);
  out = planner_->Step(now_);
  ASSERT_TRUE(out.safe_mode);
  EXPECT_NE(out.safe_mode->reason.find("Wh"), std::string::npos) << out.safe_mode->reason;
  EXPECT_EQ(StateOf(first), ObservationState::kFailed);  // committed: aborted
  EXPECT_EQ(StateOf(second), ObservationState::kRequested);
  ASSERT_EQ(out.commits.size(), 1u);
  EXPECT_EQ(out.commits[0].id, ContinuousPlanner::kEndActivityId);
  EXPECT_TRUE(planner_->metrics().safe_mode);
  now_ = 40;
  State(0, 0, {3, 0}, 0.2);
  out = planner_->Step(now_);
  EXPECT_TRUE(planner_->plan().observations.empty()) << "nothing is planned in safe mode";
}

TEST_F(PlannerTest, LeavesSafeModeOnceTheReserveIsWithinReachWithTheExitMarginAndPlansAgain) {
  MakePlanner(3000, true, [](PlannerOptions& o) { o.safe_mode_confirm_s = 20; });
  AddGoal("a", 1500, 0, 3);
  State(0, 0, {3, 0});
  planner_->Step(now_);
  ASSERT_EQ(StateOf("a"), ObservationState::kCommitted);
  // The gauge reads 20 %: too little to hold 50 minutes above the reserve. Safe mode.
  for (now_ = 10; now_ <= 40; now_ += 10) {
    State(0, 0, {3, 0}, 0.2);
    planner_->Step(now_);
  }
  ASSERT_TRUE(planner_->metrics().safe_mode);
  AddGoal("b", 1500, 800, 2);  // requested in safe mode: left out
  now_ = 50;
  State(0, 0, {3, 0}, 0.2);
  PlannerOutput out = planner_->Step(now_);
  EXPECT_EQ(StateOf("b"), ObservationState::kRequested);
  EXPECT_FALSE(out.safe_mode_exit);
  // A charge just back above what the empty plan needs is not enough: the exit margin is kept.
  now_ = 60;
  State(0, 0, {3, 0}, 0.3);
  out = planner_->Step(now_);
  EXPECT_FALSE(out.safe_mode_exit);
  // The gauge corrected: plenty again. Left once that has held for safe_mode_confirm_s.
  for (now_ = 70; now_ <= 80; now_ += 10) {
    State(0, 0, {3, 0}, 0.9);
    out = planner_->Step(now_);
    EXPECT_FALSE(out.safe_mode_exit) << "confirmed first, at t=" << now_;
  }
  now_ = 90;
  State(0, 0, {3, 0}, 0.9);
  out = planner_->Step(now_);
  ASSERT_TRUE(out.safe_mode_exit);
  EXPECT_NE(out.safe_mode_exit->reason.find("Wh"), std::string::npos) << out.safe_mode_exit->reason;
  EXPECT_EQ(planner_->metrics().safe_mode_exits, 1);
  EXPECT_TRUE(planner_->metrics().safe_mode);
  // The next Step plans the goal again and the end activity gives way to it.
  now_ = 100;
  State(0, 0, {3, 0}, 0.9);
  out = planner_->Step(now_);
  EXPECT_FALSE(planner_->plan().observations.empty());
  ASSERT_EQ(out.commits.size(), 1u);
  EXPECT_EQ(out.commits[0].id, "b");
  ASSERT_EQ(out.rescinds.size(), 1u);
  EXPECT_EQ(out.rescinds[0].id, ContinuousPlanner::kEndActivityId);
  ExpectPlanFeasible();
}

}  // namespace
}  // namespace aeroasis
