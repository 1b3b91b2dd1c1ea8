#include "aeroasis/exec/executive.hpp"

#include <gtest/gtest.h>

#include <map>

#include "../sim/test_world.hpp"

namespace aeroasis {
namespace {

using testing::FlatWorldScenario;
using testing::MakeAerobot;

// Runs the executive against a simulated aerobot at its tick rate, recording what it says and the
// truth at every capture.
struct Harness {
  explicit Harness(const ScenarioWorld& s, std::unique_ptr<SimulatedAerobot> aerobot = nullptr)
      : vehicle(aerobot ? std::move(aerobot) : MakeAerobot(s, 8000)),
        nav(vehicle->frame()),
        exec(
            {},
            [this](const CommittedActivity& a, const CapturedImage& img) {
              true_miss_m[a.id] =
                  (vehicle->truth().position_enu_m - vehicle->frame().ToEnu(a.target))
                      .head<2>()
                      .norm();
              capture_camera[a.id] = img.metadata.camera;
              capture_alt_m[a.id].push_back(
                  vehicle->frame().ToGeo(vehicle->truth().position_enu_m).alt_m);
            },
            [this](const CommittedActivity& a, const SondeDescent& d) { sondes[a.id] = d; }) {}

  void RunUntil(MissionTime end) {
    const double dt = 1.0 / exec.options().tick_rate_hz;
    for (; t <= end; t += dt) {
      vehicle->AdvanceTo(t);
      if (auto e = nav.Update(vehicle->GetTelemetry())) exec.Tick(t, *vehicle, *e);
      for (auto& m : exec.TakeMessages()) {
        if (auto* s = std::get_if<ActivityStatus>(&m)) statuses.push_back(*s);
        if (auto* u = std::get_if<VehicleStateUpdate>(&m)) updates.push_back(*u);
      }
    }
  }
  const ActivityStatus* Final(const ActivityId& id) const {
    for (auto it = statuses.rbegin(); it != statuses.rend(); ++it) {
      if (it->id == id && it->state != ActivityState::kStarted) return &*it;
    }
    return nullptr;
  }
  GeoPoint At(double east_m, double north_m) const {
    const GeoPoint g = vehicle->frame().ToGeo({east_m, north_m, 0});
    return {g.lat_deg, g.lon_deg, 0.0};
  }

  std::unique_ptr<SimulatedAerobot> vehicle;
  TelemetryNavigator nav;
  Executive exec;
  MissionTime t = 0;
  std::vector<ActivityStatus> statuses;
  std::vector<VehicleStateUpdate> updates;
  std::map<ActivityId, double> true_miss_m;
  std::map<ActivityId, CameraId> capture_camera;
  std::map<ActivityId, std::vector<double>> capture_alt_m;
  std::map<ActivityId, SondeDescent> sondes;
};

CommittedActivity Image(const ActivityId& id, const GeoPoint& target, double tolerance_m) {
  CommittedActivity a;
  a.id = id;
  a.observation_id = "obs-" + id;
  a.kind = ActivityKind::kImage;
  a.target = target;
  a.tolerance_m = tolerance_m;
  a.airspeed_mps = 8.0;
  return a;
}

TEST(Executive, FiresWithinToleranceOnAGustyFlight) {
  ScenarioWorld s = FlatWorldScenario(5.0, 250.0);
  s.wind.gust_stddev_mps = 1.5;
  s.wind.gust_timescale_s = 15.0;
  s.wind.spatial_variation_mps = 1.0;
  s.sensors.gps_noise_m = 1.0;
  Harness h(s);
  h.exec.Commit(Image("downwind", h.At(1500, 300), 30.0));
  h.exec.Commit(Image("upwind", h.At(-1200, -200), 30.0));
  h.RunUntil(1500);
  for (const char* id : {"downwind", "upwind"}) {
    const ActivityStatus* st = h.Final(id);
    ASSERT_NE(st, nullptr) << id;
    EXPECT_EQ(st->state, ActivityState::kCompleted) << id << ": " << st->reason;
    ASSERT_TRUE(h.true_miss_m.count(id));
    EXPECT_LT(h.true_miss_m[id], 30.0) << id;
    ASSERT_TRUE(st->miss_distance_m);
    EXPECT_LE(*st->miss_distance_m, 30.0);
    EXPECT_EQ(h.capture_camera[id], CameraId::kScience);
  }
  // The upwind leg is longer in time: the executive waited for the vehicle to get there.
  EXPECT_GT(h.Final("upwind")->t - h.Final("downwind")->t, 2.0 * h.Final("downwind")->t);
}

TEST(Executive, HoldsOverAnImageTargetReachedBeforeItsWindowAndCapturesWhenItOpens) {
  Harness h(FlatWorldScenario(3.0, 270.0));
  CommittedActivity a = Image("windowed", h.At(600, 0), 30.0);
  a.window_open_s = 400.0;  // the vehicle gets there in about a minute
  h.exec.Commit(a);
  h.RunUntil(600);
  const ActivityStatus* st = h.Final("windowed");
  ASSERT_NE(st, nullptr);
  EXPECT_EQ(st->state, ActivityState::kCompleted) << st->reason;
  EXPECT_GE(st->t, 400.0);
  EXPECT_LT(st->t, 460.0);  // taken soon after the window opened, not on some later pass
  ASSERT_TRUE(h.true_miss_m.count("windowed"));
  EXPECT_LT(h.true_miss_m["windowed"], 30.0);
}

TEST(Executive, StartsTheNextActivityTheMomentOneCompletes) {
  Harness h(FlatWorldScenario(4.0, 270.0));
  CommittedActivity leg;
  leg.id = "leg";
  leg.kind = ActivityKind::kTraverse;
  leg.target = h.At(800, 0);
  leg.tolerance_m = 40.0;
  h.exec.Commit(leg);
  h.exec.Commit(Image("next", h.At(1600, 0), 30.0));
  h.RunUntil(300);
  const ActivityStatus* done = h.Final("leg");
  ASSERT_NE(done, nullptr);
  EXPECT_EQ(done->state, ActivityState::kCompleted);
  const auto started = std::find_if(h.statuses.begin(), h.statuses.end(), [](const auto& s) {
    return s.id == "next" && s.state == ActivityState::kStarted;
  });
  ASSERT_NE(started, h.statuses.end());
  EXPECT_DOUBLE_EQ(started->t, done->t);
}

TEST(Executive, HonoursRescindBeforeStartAndRefusesItOnceStarted) {
  Harness h(FlatWorldScenario(0.0, 0.0));
  h.exec.Commit(Image("first", h.At(2000, 0), 30.0));
  h.exec.Commit(Image("second", h.At(3000, 0), 30.0));
  h.RunUntil(5.0);
  ASSERT_EQ(h.exec.current_activity(), std::optional<ActivityId>("first"));
  const RescindReply refused = h.exec.Rescind({"first", "test"}, h.t);
  EXPECT_FALSE(refused.honoured);
  EXPECT_NE(refused.reason.find("already started"), std::string::npos) << refused.reason;
  const RescindReply honoured = h.exec.Rescind({"second", "test"}, h.t);
  EXPECT_TRUE(honoured.honoured);
  EXPECT_EQ(h.exec.queued_count(), 0u);
  const RescindReply unknown = h.exec.Rescind({"never-committed", "test"}, h.t);
  EXPECT_FALSE(unknown.honoured);
  // The replies also reach the planner as messages.
  int replies = 0;
  for (auto& m : h.exec.TakeMessages()) replies += std::holds_alternative<RescindReply>(m);
  EXPECT_EQ(replies, 3);
  h.RunUntil(600);
  EXPECT_EQ(h.Final("second"), nullptr);
  ASSERT_NE(h.Final("first"), nullptr);
  EXPECT_EQ(h.Final("first")->state, ActivityState::kCompleted);
}

TEST(Executive, InterruptsAStartedReturnHomeAndAbortsEverythingInSafeMode) {
  Harness h(FlatWorldScenario(0.0, 0.0));
  CommittedActivity home;
  home.id = "end-of-mission";
  home.kind = ActivityKind::kTraverse;
  home.target = h.At(-3000, 0);
  home.tolerance_m = 60;
  home.interruptible = true;
  h.exec.Commit(home);
  h.RunUntil(5.0);
  ASSERT_EQ(h.exec.current_activity(), std::optional<ActivityId>("end-of-mission"));
  // Nothing is lost by stopping a traverse home: the rescind is honoured after it started.
  const RescindReply reply = h.exec.Rescind({"end-of-mission", "a goal fits"}, h.t);
  EXPECT_TRUE(reply.honoured) << reply.reason;
  EXPECT_FALSE(h.exec.current_activity());
  // Safe mode: the running and the queued activities fail with the reason, at once.
  h.exec.Commit(Image("running", h.At(2000, 0), 30.0));
  h.exec.Commit(Image("queued", h.At(3000, 0), 30.0));
  h.RunUntil(10.0);
  ASSERT_EQ(h.exec.current_activity(), std::optional<ActivityId>("running"));
  h.exec.AbortAll(h.t, "aborted: safe mode");
  h.RunUntil(11.0);
  EXPECT_FALSE(h.exec.current_activity());
  EXPECT_EQ(h.exec.queued_count(), 0u);
  for (const char* id : {"running", "queued"}) {
    ASSERT_NE(h.Final(id), nullptr) << id;
    EXPECT_EQ(h.Final(id)->state, ActivityState::kFailed);
    EXPECT_EQ(h.Final(id)->reason, "aborted: safe mode");
  }
}

TEST(Executive, AbortsOneStartedActivityOnThePlannersRequestAndKeepsTheRest) {
  Harness h(FlatWorldScenario(0.0, 0.0));
  h.exec.Commit(Image("running", h.At(2000, 0), 30.0));
  h.exec.Commit(Image("queued", h.At(3000, 0), 30.0));
  h.exec.Commit(Image("later", h.At(4000, 0), 30.0));
  h.RunUntil(5.0);
  ASSERT_EQ(h.exec.current_activity(), std::optional<ActivityId>("running"));
  EXPECT_TRUE(h.exec.Abort({"running", "reached after the mission's end"}, h.t));
  EXPECT_TRUE(h.exec.Abort({"later", "no longer fits"}, h.t));
  EXPECT_FALSE(h.exec.Abort({"never-committed", "test"}, h.t));
  h.RunUntil(600);
  ASSERT_NE(h.Final("running"), nullptr);
  EXPECT_EQ(h.Final("running")->state, ActivityState::kFailed);
  EXPECT_EQ(h.Final("running")->reason, "aborted: reached after the mission's end");
  ASSERT_NE(h.Final("later"), nullptr);
  EXPECT_EQ(h.Final("later")->reason, "aborted: no longer fits");
  // The one left in the queue is flown next.
  ASSERT_NE(h.Final("queued"), nullptr);
  EXPECT_EQ(h.Final("queued")->state, ActivityState::kCompleted);
}

TEST(Executive, LandsTheVehicleAndTheLandingEndsIt) {
  Harness h(FlatWorldScenario(4.0, 270.0));
  CommittedActivity land;
  land.id = "end-of-mission";
  land.kind = ActivityKind::kLand;
  land.target = h.At(0, 0);
  h.exec.Commit(land);
  h.RunUntil(30.0);
  ASSERT_NE(h.Final("end-of-mission"), nullptr);
  EXPECT_EQ(h.Final("end-of-mission")->state, ActivityState::kCompleted);
  EXPECT_EQ(h.vehicle->GetTelemetry().mode, GuidanceMode::kLanded);
  EXPECT_EQ(h.vehicle->truth().power_w, 0.0);
}

TEST(Executive, FailsAnActivityWhoseDeadlinePassesAndSaysHowFarOff) {
  Harness h(FlatWorldScenario(6.0, 90.0));  // a strong headwind on an eastbound leg
  CommittedActivity a = Image("late", h.At(3000, 0), 30.0);
  a.deadline_s = 120.0;
  h.exec.Commit(a);
  h.RunUntil(200);
  const ActivityStatus* st = h.Final("late");
  ASSERT_NE(st, nullptr);
  EXPECT_EQ(st->state, ActivityState::kFailed);
  EXPECT_NE(st->reason.find("deadline"), std::string::npos) << st->reason;
  EXPECT_NEAR(st->t, 120.0, 0.2);
}

TEST(Executive, ReportsAVehicleRejectionAsAFailureWithTheReason) {
  Harness h(FlatWorldScenario(0.0, 0.0));
  CommittedActivity a = Image("too-fast", h.At(500, 0), 30.0);
  a.airspeed_mps = 40.0;
  h.exec.Commit(a);
  h.RunUntil(1.0);
  const ActivityStatus* st = h.Final("too-fast");
  ASSERT_NE(st, nullptr);
  EXPECT_EQ(st->state, ActivityState::kFailed);
  EXPECT_NE(st->reason.find("airspeed"), std::string::npos) << st->reason;
}

TEST(Executive, WaitsForEarliestStartAndHoldsStationForItsDuration) {
  Harness h(FlatWorldScenario(3.0, 0.0));
  CommittedActivity hold;
  hold.id = "hold";
  hold.kind = ActivityKind::kStationKeep;
  hold.target = h.At(0, 0);
  hold.radius_m = 60.0;
  hold.duration_s = 100.0;
  hold.earliest_start_s = 50.0;
  h.exec.Commit(hold);
  h.RunUntil(60);
  ASSERT_FALSE(h.statuses.empty());
  EXPECT_NEAR(h.statuses.front().t, 50.0, 0.11);
  // By t=50 the vehicle has flown 400 m on: the 100 s hold counts once it is back on station.
  h.RunUntil(400);
  const ActivityStatus* done = h.Final("hold");
  ASSERT_NE(done, nullptr);
  EXPECT_EQ(done->state, ActivityState::kCompleted);
  EXPECT_GT(done->t, 150.0 + 400.0 / 12.0);
  EXPECT_LT(done->t, 150.0 + 150.0);
  ASSERT_TRUE(done->miss_distance_m);
  EXPECT_LE(*done->miss_distance_m, 60.0);
}

TEST(Executive, CountsAStationKeepHoldFromArrivalNotFromTheCommand) {
  Harness h(FlatWorldScenario(2.0, 0.0));
  CommittedActivity hold;
  hold.id = "far-hold";
  hold.kind = ActivityKind::kStationKeep;
  hold.target = h.At(800, 0);  // about 100 s of flight away
  hold.radius_m = 60.0;
  hold.duration_s = 60.0;
  h.exec.Commit(hold);
  h.RunUntil(400);
  const ActivityStatus* done = h.Final("far-hold");
  ASSERT_NE(done, nullptr);
  EXPECT_EQ(done->state, ActivityState::kCompleted) << done->reason;
  ASSERT_TRUE(done->miss_distance_m);
  EXPECT_LE(*done->miss_distance_m, 60.0);
  EXPECT_GT(done->t, 60.0 + 800.0 / 12.0);  // not before it could have got there and held
}

TEST(Executive, SurveysASiteFromLowAltitudeAndClimbsBack) {
  Harness h(FlatWorldScenario(3.0, 270.0));
  CommittedActivity survey;
  survey.id = "survey";
  survey.observation_id = "obs-survey";
  survey.kind = ActivityKind::kSurvey;
  survey.target = h.At(500, 200);
  survey.tolerance_m = 40.0;
  survey.radius_m = 40.0;
  survey.airspeed_mps = 8.0;
  survey.survey_altitude_m = 950.0;  // 100 m above the flat ground, 100 m below the cruise
  survey.cruise_altitude_m = 1050.0;
  survey.duration_s = 60.0;
  survey.capture_interval_s = 20.0;
  h.exec.Commit(survey);
  h.RunUntil(600);
  const ActivityStatus* done = h.Final("survey");
  ASSERT_NE(done, nullptr);
  EXPECT_EQ(done->state, ActivityState::kCompleted) << done->reason;
  EXPECT_NE(done->reason.find("surveyed"), std::string::npos) << done->reason;
  // Images at the survey altitude: one on arrival, every 20 s, one at the end of the hold.
  const auto& alts = h.capture_alt_m["survey"];
  ASSERT_GE(alts.size(), 4u);
  for (double alt : alts) EXPECT_NEAR(alt, 950.0, 12.0);  // reached on the navigation estimate
  EXPECT_LE(h.true_miss_m["survey"], 40.0);
  // Back at the cruise altitude when it reports completion.
  EXPECT_NEAR(h.vehicle->frame().ToGeo(h.vehicle->truth().position_enu_m).alt_m, 1050.0, 10.0);
}

TEST(Executive, ReleasesASondeOverItsTargetAndFailsTheNextWhenNoneAreLeft) {
  ScenarioWorld s = FlatWorldScenario(4.0, 270.0);
  VehicleProfile profile = VehicleProfile::JplFieldAerobot();
  profile.sonde_count = 1;
  profile.sonde_descent_rate_mps = 5.0;
  const LocalFrame frame(s.origin, s.body);
  Harness h(s, std::make_unique<SimulatedAerobot>(profile, s, testing::FlatTerrain(frame, 8000, 40),
                                                  SimulatedAerobotOptions{}));
  CommittedActivity drop;
  drop.kind = ActivityKind::kSondeRelease;
  drop.tolerance_m = 30.0;
  drop.airspeed_mps = 8.0;
  drop.id = "drop-1";
  drop.target = h.At(600, 0);
  h.exec.Commit(drop);
  drop.id = "drop-2";
  drop.target = h.At(600, 400);
  h.exec.Commit(drop);
  h.RunUntil(400);
  const ActivityStatus* first = h.Final("drop-1");
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(first->state, ActivityState::kCompleted) << first->reason;
  ASSERT_EQ(h.sondes.count("drop-1"), 1u);
  const SondeDescent& d = h.sondes["drop-1"];
  // 200 m down at 5 m/s in a 4 m/s westerly: about 40 s, landing about 160 m east of the release.
  EXPECT_NEAR(d.descent_s, 40.0, 2.0);
  const Eigen::Vector3d drift = frame.ToEnu(d.landing_position) - frame.ToEnu(d.release_position);
  EXPECT_NEAR(drift.x(), 160.0, 30.0);
  EXPECT_NEAR(d.surface_elevation_m, 850.0, 1.0);
  ASSERT_GE(d.profile.size(), 2u);
  EXPECT_GT(d.profile.front().alt_m, d.profile.back().alt_m);
  const ActivityStatus* second = h.Final("drop-2");
  ASSERT_NE(second, nullptr);
  EXPECT_EQ(second->state, ActivityState::kFailed);
  EXPECT_NE(second->reason.find("none left"), std::string::npos) << second->reason;
  EXPECT_EQ(h.vehicle->GetTelemetry().sondes_remaining, 0);
}

TEST(Executive, SendsVehicleStateToThePlannerAtItsReportRate) {
  Harness h(FlatWorldScenario(3.0, 0.0));
  h.RunUntil(10.0);
  ASSERT_GE(h.updates.size(), 9u);
  ASSERT_LE(h.updates.size(), 12u);
  EXPECT_TRUE(h.updates.back().wind_en_mps);
  EXPECT_NEAR(h.updates.back().battery_soc, h.vehicle->truth().battery_soc, 1e-3);
}

// The planner hears of the vehicle only through the executive's state updates: those carry the
// navigation estimate the executive was given, never the simulator's truth.
TEST(Executive, ReportsTheEstimatedStateToThePlannerNotTheTruth) {
  auto vehicle = MakeAerobot(FlatWorldScenario(3.0, 0.0), 8000);
  Executive exec({}, nullptr);
  const LocalFrame& frame = vehicle->frame();
  std::vector<VehicleStateUpdate> updates;
  for (double t = 0; t <= 5.0; t += 0.1) {
    vehicle->AdvanceTo(t);
    NavigationEstimate wrong;  // 300 m east of the truth, and a made-up wind
    wrong.t = t;
    wrong.position = frame.ToGeo(vehicle->truth().position_enu_m + Eigen::Vector3d(300, 0, 0));
    wrong.velocity_enu_mps = Eigen::Vector3d(1, 2, 0);
    wrong.wind_en_mps = Eigen::Vector2d(-7, 7);
    wrong.dead_reckoning = true;
    exec.Tick(t, *vehicle, wrong);
    for (auto& m : exec.TakeMessages()) {
      if (auto* u = std::get_if<VehicleStateUpdate>(&m)) updates.push_back(*u);
    }
  }
  ASSERT_GE(updates.size(), 4u);
  for (const VehicleStateUpdate& u : updates) {
    const Eigen::Vector3d offset = frame.ToEnu(u.position) - vehicle->truth().position_enu_m;
    EXPECT_GT(offset.x(), 250.0);  // the estimate's position (the truth has moved on since)
    EXPECT_EQ(u.velocity_enu_mps, Eigen::Vector3d(1, 2, 0));
    ASSERT_TRUE(u.wind_en_mps);
    EXPECT_EQ(*u.wind_en_mps, Eigen::Vector2d(-7, 7));
    EXPECT_TRUE(u.position_from_dead_reckoning);
  }
}

TEST(TelemetryNavigator, DeadReckonsThroughAGpsOutage) {
  ScenarioWorld s = FlatWorldScenario(4.0, 300.0);
  s.sensors.gps_noise_m = 1.0;
  auto v = MakeAerobot(s, 8000);
  TelemetryNavigator nav(v->frame());
  ASSERT_TRUE(v->Hold().accepted);
  for (double t = 0; t <= 60; t += 0.1) {
    v->AdvanceTo(t);
    nav.Update(v->GetTelemetry());
  }
  v->InjectGpsOutage(60.0);
  std::optional<NavigationEstimate> e;
  for (double t = 60.1; t <= 100; t += 0.1) {
    v->AdvanceTo(t);
    e = nav.Update(v->GetTelemetry());
  }
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->dead_reckoning);
  const double err = (v->frame().ToEnu(e->position) - v->truth().position_enu_m).head<2>().norm();
  EXPECT_LT(err, 40.0);
}

}  // namespace
}  // namespace aeroasis
