// The onboard autonomy loop (mission/): typed events through a caller's sink, the planning
// policies as strategies, and a campaign's shared onboard science stream and terrain.
#include "aeroasis/mission/mission.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/mission/scenario.hpp"

namespace aeroasis {
namespace {

// Answers a fixed wind and counts what the oracle is asked.
class FixedWorld final : public WorldKnowledge {
 public:
  Eigen::Vector2d LegWindEnMps(const Eigen::Vector2d&, const Eigen::Vector2d&, MissionTime,
                               MissionTime) const override {
    return {3, -1};
  }
  std::vector<double> HoldWindSpeedsMps(const std::vector<Eigen::Vector2d>& places, MissionTime,
                                        MissionTime) const override {
    return std::vector<double>(places.size(), 2.0);
  }
};

TEST(PlanningStrategies, TheContinuousPlannerStepsOnEveryUpdateAndIntervalWithTheFiltersWind) {
  const auto s = MakeContinuousStrategy();
  EXPECT_EQ(s->policy(), PlanningPolicy::kContinuous);
  EXPECT_FALSE(s->open_loop());
  EXPECT_TRUE(s->PlannerDue(true, false, true));
  EXPECT_TRUE(s->PlannerDue(false, true, true));
  EXPECT_FALSE(s->PlannerDue(false, false, true));
  EXPECT_FALSE(s->PlanningWind(100).has_value());
  EXPECT_EQ(s->outlook(), nullptr);
}

TEST(PlanningStrategies, TheStaticPlanIsMadeOnceWithTheForecast) {
  const auto s = MakeStaticStrategy({2, 5});
  EXPECT_TRUE(s->open_loop());
  EXPECT_TRUE(s->PlannerDue(false, false, false));
  EXPECT_FALSE(s->PlannerDue(true, true, true));
  const auto wind = s->PlanningWind(0);
  ASSERT_TRUE(wind);
  EXPECT_DOUBLE_EQ(wind->x(), 2);
  EXPECT_DOUBLE_EQ(wind->y(), 5);
}

TEST(PlanningStrategies, TheOracleReplansLikeTheContinuousPlannerToldTheTrueWindsAhead) {
  FixedWorld world;
  const auto s = MakeOracleStrategy(world);
  EXPECT_FALSE(s->open_loop());
  EXPECT_TRUE(s->PlannerDue(true, false, true));
  EXPECT_FALSE(s->PlannerDue(false, false, true));
  // The planner is told the winds (the outlook); the executive's estimate is not overridden.
  EXPECT_FALSE(s->PlanningWind(600).has_value());
  EXPECT_EQ(s->outlook(), &world);
}

Scenario ShortFieldDemo(double duration_s) {
  auto scenario = LoadScenario("field-demo");
  EXPECT_TRUE(scenario) << scenario.error().message;
  scenario->duration_s = duration_s;
  return *scenario;
}

// The stream of opportunistic requests a run's events show: (t, id, signature).
std::vector<std::tuple<double, std::string, std::string>> Requests(const MemoryEventSink& sink) {
  std::vector<std::tuple<double, std::string, std::string>> out;
  for (const EventRecord& r : sink.records()) {
    if (const auto* e = std::get_if<OpportunisticRequestEvent>(&r.event))
      out.emplace_back(r.t, e->id, e->signature);
  }
  return out;
}

// One continuous run, then the static and oracle policies given its onboard stream: one test,
// so the missions are flown once (about 25 s of CPU).
TEST(OnboardLoop, WritesTypedEventsAndEveryPolicySeesTheContinuousRunsOnboardStream) {
  const Scenario scenario = ShortFieldDemo(600);
  MemoryEventSink continuous_events;
  MissionOptions options;
  options.progress = false;
  options.event_sink = &continuous_events;
  auto continuous = RunMission(scenario, options);
  ASSERT_TRUE(continuous) << continuous.error().message;

  // Typed events in the order the loop lives them: the ground goals at t = 0 before any plan,
  // each commit after a plan, every lifecycle step with a reason.
  const std::vector<EventRecord>& records = continuous_events.records();
  ASSERT_FALSE(records.empty());
  const auto first_plan = std::find_if(records.begin(), records.end(), [](const EventRecord& r) {
    return std::holds_alternative<PlanUpdatedEvent>(r.event);
  });
  ASSERT_NE(first_plan, records.end());
  int ground_goals_before_plan = 0;
  for (auto it = records.begin(); it != first_plan; ++it) {
    EXPECT_FALSE(std::holds_alternative<CommitEvent>(it->event));
    if (const auto* g = std::get_if<GoalReceivedEvent>(&it->event)) {
      EXPECT_EQ(g->origin, "ground");
      EXPECT_DOUBLE_EQ(it->t, 0);
      ++ground_goals_before_plan;
    }
  }
  EXPECT_GE(ground_goals_before_plan, 1);
  for (std::size_t i = 1; i < records.size(); ++i) EXPECT_GE(records[i].t, records[i - 1].t - 30);
  for (const ObservationStateEvent& e : continuous_events.Of<ObservationStateEvent>())
    EXPECT_FALSE(e.reason.empty()) << e.id;
  EXPECT_FALSE(continuous_events.Of<CommitEvent>().empty());

  // The stream: raised by analysis, kept in the result in the order of the events.
  const auto raised = Requests(continuous_events);
  ASSERT_FALSE(raised.empty()) << "no onboard request in the first 600 s";
  ASSERT_EQ(continuous->onboard_requests.size(), raised.size());
  for (std::size_t i = 0; i < raised.size(); ++i)
    EXPECT_DOUBLE_EQ(continuous->onboard_requests[i].t, std::get<0>(raised[i]));

  // A campaign makes the scenario's terrain once and hands it to every mission: the same
  // mission to the last digit.
  auto terrain = MakeScenarioTerrain(scenario);
  ASSERT_TRUE(terrain) << terrain.error().message;
  {
    MissionOptions shared = options;
    shared.event_sink = nullptr;
    shared.terrain = *terrain;
    auto again = RunMission(scenario, shared);
    ASSERT_TRUE(again) << again.error().message;
    nlohmann::json a = MissionSummaryJson(*continuous);
    nlohmann::json b = MissionSummaryJson(*again);
    for (nlohmann::json* j : {&a, &b}) {
      j->erase("wall_s");
      j->erase("wall_breakdown_s");
    }
    EXPECT_EQ(a, b);
  }

  for (PlanningPolicy policy : {PlanningPolicy::kStatic, PlanningPolicy::kOracle}) {
    SCOPED_TRACE(PlanningPolicyName(policy));
    MemoryEventSink events;
    MissionOptions given = options;
    given.policy = policy;
    given.event_sink = &events;
    given.terrain = *terrain;
    given.onboard_request_stream = continuous->onboard_requests;
    auto run = RunMission(scenario, given);
    ASSERT_TRUE(run) << run.error().message;
    EXPECT_EQ(run->policy, PlanningPolicyName(policy));
    EXPECT_EQ(Requests(events), raised);  // the same goals at the same times
    std::set<std::string> onboard_goals;
    for (const GoalReceivedEvent& g : events.Of<GoalReceivedEvent>())
      if (g.origin == "onboard") onboard_goals.insert(g.id);
    EXPECT_EQ(onboard_goals.size(), raised.size());
  }
}

// Counts what it is shown and can be told to fail.
class CountingObserver final : public FlightObserver {
 public:
  Status OnNavigationFrame(const CapturedImage& image, const Telemetry&,
                           const std::optional<NavigationEstimate>& nav,
                           const TrueVehicleState& truth) override {
    frame_times.push_back(image.metadata.t);
    navigated += nav ? 1 : 0;
    last_truth_t = truth.t;
    if (fail_at_frame >= 0 && static_cast<int>(frame_times.size()) > fail_at_frame) {
      return Fail("recorder: disk full");
    }
    return {};
  }
  Status OnActivityImage(const CommittedActivity& a, const CapturedImage&,
                         const TrueVehicleState&) override {
    activity_images.push_back(a.id);
    return {};
  }
  std::vector<double> frame_times;
  int navigated = 0;
  double last_truth_t = -1;
  std::vector<std::string> activity_images;
  int fail_at_frame = -1;
};

// `aeroasis sim`'s flight: the scripted route through the same loop, no planner, no science.
TEST(OnboardLoop, FliesTheScriptedRouteWithoutThePlannerAndShowsTheObserverEveryFrame) {
  Scenario scenario = ShortFieldDemo(300);
  ASSERT_FALSE(scenario.route.empty());
  scenario.mission.goals_yaml.clear();  // a scripted flight needs no ground goals
  MemoryEventSink events;
  CountingObserver observer;
  MissionOptions options;
  options.progress = false;
  options.event_sink = &events;
  options.observer = &observer;
  options.navigation = MissionNavigation::kTelemetry;
  options.fly_scripted_route = true;
  options.onboard_science = false;
  auto run = RunMission(scenario, options);
  ASSERT_TRUE(run) << run.error().message;

  // The route is committed at t = 0, in its order, and nothing else ever is.
  const auto commits = events.Of<CommitEvent>();
  ASSERT_EQ(commits.size(), scenario.route.size());
  for (std::size_t i = 0; i < commits.size(); ++i) EXPECT_EQ(commits[i].id, scenario.route[i].id);
  EXPECT_TRUE(events.Of<PlanUpdatedEvent>().empty()) << "the planner never steps";
  EXPECT_TRUE(events.Of<GoalReceivedEvent>().empty());
  EXPECT_TRUE(events.Of<ScienceFrameEvent>().empty()) << "no onboard science";
  // A frame every navigation interval, each shown with the truth of its tick.
  const auto expected_frames =
      static_cast<std::size_t>(std::floor(300 / scenario.nav_frame_interval_s + 1e-9)) + 1;
  ASSERT_EQ(observer.frame_times.size(), expected_frames);
  EXPECT_NEAR(observer.frame_times[1] - observer.frame_times[0], scenario.nav_frame_interval_s,
              1e-6);
  EXPECT_GE(observer.navigated, static_cast<int>(expected_frames) - 1);
  EXPECT_NEAR(observer.last_truth_t, 300, 1e-6);
  // The first scripted image was taken and shown; the executive reported it completed.
  ASSERT_FALSE(observer.activity_images.empty());
  EXPECT_EQ(observer.activity_images[0], scenario.route[0].id);
  bool completed = false;
  for (const ActivityStatusEvent& e : events.Of<ActivityStatusEvent>())
    completed |= e.id == scenario.route[0].id && e.state == "completed";
  EXPECT_TRUE(completed);

  // The observer's error ends the mission with it.
  CountingObserver failing;
  failing.fail_at_frame = 3;
  options.observer = &failing;
  options.event_sink = nullptr;
  auto failed = RunMission(scenario, options);
  ASSERT_FALSE(failed);
  EXPECT_NE(failed.error().message.find("disk full"), std::string::npos);
  EXPECT_EQ(failing.frame_times.size(), 4u);

  // Without a route to fly, a scripted flight is refused naming the field.
  scenario.route.clear();
  auto refused = RunMission(scenario, options);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("route"), std::string::npos) << refused.error().message;
}

TEST(MissionSummary, TheOnboardStreamRoundTripsThroughSummaryJson) {
  MissionResult r;
  ObservationRequest q;
  q.location = {34.6012345678901, -117.38123456789, 0};
  q.value = 0.7321;
  q.kind = SiteRequestKind::kLowAltitudeSurvey;
  q.signature = "dunes";
  q.support = 4;
  q.extent_m = 81.25;
  q.area_m2 = 1234.5;
  r.onboard_requests = {{412.5, q}, {600, q}};
  const nlohmann::json summary = nlohmann::json::parse(MissionSummaryJson(r).dump());
  auto back = OnboardRequestsFromSummary(summary, "summary.json");
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->size(), 2u);
  EXPECT_DOUBLE_EQ((*back)[0].t, 412.5);
  EXPECT_EQ((*back)[0].request.kind, SiteRequestKind::kLowAltitudeSurvey);
  EXPECT_EQ((*back)[0].request.location.lat_deg, q.location.lat_deg);  // exactly
  EXPECT_EQ((*back)[0].request.extent_m, q.extent_m);
  EXPECT_EQ((*back)[1].request.support, 4);
}

TEST(MissionSummary, AMalformedStreamIsRefusedNamingTheField) {
  nlohmann::json summary = {{"onboard_requests", {{{"t", 5}, {"signature", "dunes"}}}}};
  auto back = OnboardRequestsFromSummary(summary, "runs/1-continuous/summary.json");
  ASSERT_FALSE(back);
  EXPECT_NE(back.error().message.find("runs/1-continuous/summary.json: onboard_requests[0].kind"),
            std::string::npos)
      << back.error().message;
  summary = {{"onboard_requests",
              {{{"t", 5}, {"signature", "dunes"}, {"kind", "teleport"}, {"value", 1}}}}};
  back = OnboardRequestsFromSummary(summary, "s.json");
  ASSERT_FALSE(back);
  EXPECT_NE(back.error().message.find("kind: unknown request kind 'teleport'"), std::string::npos);
  EXPECT_FALSE(OnboardRequestsFromSummary(nlohmann::json::object(), "s.json"));
}

}  // namespace
}  // namespace aeroasis
