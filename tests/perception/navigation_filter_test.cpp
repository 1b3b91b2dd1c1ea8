// The navigation filter and the pipeline around it, on a simulated flight with known truth:
// wind estimation, coasting through a gap with no image overlap and recovering after it, and the
// pose-graph smoother closing a loop.
#include "aeroasis/perception/navigation_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/perception/trajectory_smoother.hpp"
#include "aeroasis/perception/visual_navigator.hpp"
#include "aeroasis/sim/scenario_world.hpp"
#include "aeroasis/sim/simulated_aerobot.hpp"

namespace aeroasis {
namespace {

// A westerly of 5 m/s (blowing toward the east) over a small generated desert.
constexpr const char* kScenario = R"(name: nav-test
vehicle: jpl-field-aerobot
seed: 9
origin: {lat_deg: 34.6, lon_deg: -117.38, alt_m: 850}
start: {alt_m: 970, heading_deg: 0, airspeed_mps: 8}
terrain: {source: generated, style: mojave, seed: 4, extent_m: 1100, resolution_m: 2, base_elevation_m: 850, relief_m: 5}
wind: {mean_speed_mps: 5, from_direction_deg: 270, gust_stddev_mps: 0.3, gust_timescale_s: 30}
sensors: {gps_noise_m: 1.5}
cameras:
  navigation: {width_px: 400, height_px: 300, hfov_deg: 50}
  science: {width_px: 160, height_px: 120}
)";

struct World {
  LocalFrame frame;
  std::unique_ptr<SimulatedAerobot> vehicle;
};

World MakeWorld() {
  auto scenario = ParseScenarioWorld(kScenario, "nav-test");
  EXPECT_TRUE(scenario) << scenario.error().message;
  const LocalFrame frame(scenario->origin, scenario->body);
  auto terrain = MakeTerrain(scenario->terrain, frame, "nav-test");
  EXPECT_TRUE(terrain) << terrain.error().message;
  auto vehicle = SimulatedAerobot::FromScenario(
      *scenario, std::make_shared<const Terrain>(std::move(*terrain)));
  EXPECT_TRUE(vehicle) << vehicle.error().message;
  return World{frame, std::move(*vehicle)};
}

void GoTo(World& w, double east_m, double north_m) {
  GeoPoint target = w.frame.ToGeo(Eigen::Vector3d(east_m, north_m, 0));
  target.alt_m = 0;  // keep the altitude
  ASSERT_TRUE(w.vehicle->GoTo({target, 8}).accepted);
}

TEST(NavigationFilter, WindEstimateConvergesToTheSimulatedWind) {
  World w = MakeWorld();
  GoTo(w, 0, 2000);  // north, across the wind: the crab angle is what the anemometer sees
  NavigationFilter filter(w.frame);
  for (int k = 0; k <= 300; ++k) {
    const double t = k;
    if (k == 120) GoTo(w, -2000, 1200);  // turn upwind, so the wind is seen from two sides
    w.vehicle->AdvanceTo(t);
    const Telemetry tm = w.vehicle->GetTelemetry();
    const SensorReadings& s = tm.sensors;
    if (!filter.initialized()) {
      ASSERT_TRUE(s.gps && s.compass_heading_deg);
      filter.Initialize(t, w.frame.ToEnu(s.gps->position), s.gps->horizontal_sigma_m,
                        *s.compass_heading_deg, 5);
      continue;
    }
    filter.Predict(t, s.imu);
    if (s.gps) filter.UpdateGps(*s.gps);
    if (s.compass_heading_deg) filter.UpdateCompass(*s.compass_heading_deg);
    if (s.anemometer) filter.UpdateAirspeed(*s.anemometer);
    if (s.baro_altitude_m) filter.UpdateBaro(*s.baro_altitude_m);
  }
  const NavigationSolution nav = filter.Solution();
  const Eigen::Vector2d truth = w.vehicle->truth().wind_enu_mps.head<2>();
  EXPECT_NEAR(truth.x(), 5.0, 1.0);  // the scenario's westerly, with gusts
  EXPECT_LT((nav.wind_en_mps - truth).norm(), 0.6)
      << "estimate " << nav.wind_en_mps.transpose() << " truth " << truth.transpose();
  EXPECT_LT(nav.wind_sigma_mps.maxCoeff(), 0.5);
  EXPECT_EQ(nav.status, NavigationStatus::kTracked);
  EXPECT_LT((nav.position_enu_m - w.vehicle->truth().position_enu_m).head<2>().norm(), 4.0);
}

// The pipeline with GPS for the first two frames only, over a flight whose camera goes dark for
// 24 s: the first frame after the gap has no overlap with the last one before it.
TEST(NavigationFilter, CoastsThroughANoOverlapGapAndRecovers) {
  World w = MakeWorld();
  GoTo(w, 300, 2000);
  VisualNavigatorOptions options;
  options.gps_denied = true;
  options.motion.tilt_prior_sigma_deg = 0.3;  // the simulated inclinometers
  options.max_loop_closures_per_frame = 0;    // a straight flight never revisits ground
  options.max_loop_closures_when_coasting = 0;
  auto nav = VisualNavigator::Create(w.frame, options);
  ASSERT_TRUE(nav) << nav.error().message;

  struct Seen {
    double t;
    FrameReport report;
    Eigen::Vector3d truth;
  };
  std::vector<Seen> frames;
  for (int k = 0; k <= 54; ++k) {
    const double t = k;
    w.vehicle->AdvanceTo(t);
    const Telemetry tm = w.vehicle->GetTelemetry();
    const bool camera_dark = t > 18 && t < 42;
    if (k % 2 == 0 && !camera_dark) {
      auto image = w.vehicle->Capture(CameraId::kNavigation);
      ASSERT_TRUE(image);
      auto report = nav->ProcessFrame(*image, tm);
      ASSERT_TRUE(report) << report.error().message;
      frames.push_back({t, *report, w.vehicle->truth().position_enu_m});
    } else {
      nav->ProcessTelemetry(tm);  // gyro, compass, anemometer, baro at 1 Hz
    }
  }
  const auto at = [&](double t) -> const Seen& {
    for (const Seen& s : frames)
      if (s.t == t) return s;
    ADD_FAILURE() << "no frame at " << t;
    return frames.front();
  };
  const auto error = [](const Seen& s) {
    return (s.report.solution.position_enu_m - s.truth).head<2>().norm();
  };
  // Before the gap: image-tracked.
  EXPECT_TRUE(at(18).report.registered);
  EXPECT_EQ(at(18).report.solution.status, NavigationStatus::kTracked);
  // Across the gap: no overlap, so no registration; dead reckoning on airspeed, heading and the
  // wind learnt before, and the solution says it is coasting.
  const Seen& after_gap = at(42);
  EXPECT_FALSE(after_gap.report.registration.accepted());
  EXPECT_FALSE(after_gap.report.registered);
  EXPECT_EQ(after_gap.report.solution.status, NavigationStatus::kCoasting);
  EXPECT_GT(after_gap.report.solution.seconds_since_tracked, 20.0);
  EXPECT_LT(error(after_gap), 25.0);
  // The next frame overlaps the first one after the gap: tracked again, and the error stays
  // where dead reckoning left it instead of growing.
  EXPECT_TRUE(at(44).report.registered);
  EXPECT_EQ(at(44).report.solution.status, NavigationStatus::kTracked);
  EXPECT_EQ(frames.back().report.solution.status, NavigationStatus::kTracked);
  EXPECT_LT(error(frames.back()), error(after_gap) + 8.0);
  // And the wind was estimated without GPS: image ground velocity minus anemometer air velocity.
  const Eigen::Vector2d truth_wind = w.vehicle->truth().wind_enu_mps.head<2>();
  EXPECT_LT((frames.back().report.solution.wind_en_mps - truth_wind).norm(), 1.0);
}

TEST(NavigationFilter, ImageMotionOutsideTheGateIsRejected) {
  const LocalFrame frame(GeoPoint{34.6, -117.38, 850});
  NavigationFilter filter(frame);
  filter.Initialize(0, Eigen::Vector3d::Zero(), 1.0, 90, 1.0);
  filter.Predict(2.0);
  GroundMotion absurd;
  absurd.displacement_level_m = Eigen::Vector2d(2000, 0);  // 1 km/s
  absurd.covariance = Eigen::Vector3d(0.25, 0.25, 1e-4).asDiagonal();
  EXPECT_EQ(filter.UpdateMotion(absurd), UpdateOutcome::kRejected);
  GroundMotion plausible = absurd;
  plausible.displacement_level_m = Eigen::Vector2d(16, 0);
  EXPECT_EQ(filter.UpdateMotion(plausible), UpdateOutcome::kApplied);
  // Heading 90: forward is east.
  EXPECT_NEAR(filter.Solution().position_enu_m.x(), 16.0, 1.0);
  EXPECT_NEAR(filter.Solution().position_enu_m.y(), 0.0, 1.0);
}

TEST(NavigationFilter, CompassFarFromAWellKnownHeadingIsRejectedButResetsAnUnknownOne) {
  const LocalFrame frame(GeoPoint{34.6, -117.38, 850});
  NavigationFilter filter(frame);
  filter.Initialize(0, Eigen::Vector3d::Zero(), 1.0, 45, 1.0);
  EXPECT_EQ(filter.UpdateCompass(225), UpdateOutcome::kRejected);
  EXPECT_NEAR(filter.Solution().heading_deg, 45.0, 0.5);
  // A few seconds with no gyro and no images: the vehicle may have turned, and only the compass
  // can say by how much. Outside the gate but with the heading this uncertain, it is adopted.
  filter.Predict(4.0);
  EXPECT_GT(filter.Solution().heading_sigma_deg, 15.0);
  EXPECT_EQ(filter.UpdateCompass(225), UpdateOutcome::kHeadingReset);
  EXPECT_NEAR(filter.Solution().heading_deg, 225.0, 0.5);
}

TEST(NavigationFilter, OptionsValidationNamesTheField) {
  NavigationFilterOptions o;
  o.compass_sigma_deg = -1;
  const auto v = o.Validate();
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("compass_sigma_deg"), std::string::npos);
  VisualNavigatorOptions n;
  n.gps_frames_when_denied = 0;
  const auto nv = n.Validate();
  ASSERT_FALSE(nv);
  EXPECT_NE(nv.error().message.find("gps_frames_when_denied"), std::string::npos);
  // The recovery's own and its index's.
  for (const auto& [set, field] :
       std::vector<std::pair<std::function<void(VisualNavigatorOptions&)>, std::string>>{
           {[](VisualNavigatorOptions& x) { x.max_place_candidates = 21; }, "max_place_candidates"},
           {[](VisualNavigatorOptions& x) { x.relocalization_min_inliers = 0; },
            "relocalization_min_inliers"},
           {[](VisualNavigatorOptions& x) { x.places.max_match_distance_bits = 0; },
            "max_match_distance_bits"}}) {
    VisualNavigatorOptions bad;
    set(bad);
    const auto r = bad.Validate();
    ASSERT_FALSE(r) << field;
    EXPECT_NE(r.error().message.find(field), std::string::npos) << r.error().message;
  }
}

// A square flown with a small heading bias in the odometry drifts; one loop closure (the last
// keyframe sees the first one's ground) pulls the end back.
TEST(TrajectorySmoother, LoopClosureRemovesMostOfTheDriftAroundASquare) {
  const auto run = [](bool close_loop) {
    TrajectorySmoother smoother;
    const int per_side = 8;
    const double step_m = 20;
    Rng rng(3);
    Pose2D dead_reckoned;  // what the odometry alone says
    dead_reckoned.heading_deg = 90;
    const int id0 = smoother.AddKeyframe(0, dead_reckoned);
    smoother.AddPositionPrior(id0, Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity() * 0.01);
    smoother.AddHeadingPrior(id0, 90, 0.1);
    int previous = id0;
    for (int k = 1; k <= 4 * per_side; ++k) {
      // True motion: 20 m forward, a 90 degree left turn at each corner (heading decreases).
      const bool corner = k % per_side == 0;
      const double true_turn = corner ? -90.0 : 0.0;
      // Measured: the heading change is biased by 1 degree a step, plus noise.
      const double measured_turn = true_turn + 1.0 + rng.Normal(0, 0.1);
      const Eigen::Vector2d measured_d(step_m + rng.Normal(0, 0.1), rng.Normal(0, 0.1));
      dead_reckoned.position_en_m += EnFromLevel(dead_reckoned.heading_deg) * measured_d;
      dead_reckoned.heading_deg += measured_turn;
      const int id = smoother.AddKeyframe(k, dead_reckoned);
      const Eigen::Matrix3d cov =
          Eigen::Vector3d(0.01, 0.01, std::pow(DegToRad(1.0), 2)).asDiagonal();
      EXPECT_TRUE(smoother.AddRelative(previous, id, measured_d, measured_turn, cov,
                                       RelativeKind::kDeadReckoning));
      previous = id;
    }
    if (close_loop) {
      // The last keyframe is back over the start, heading as at the start.
      EXPECT_TRUE(smoother.AddRelative(id0, previous, Eigen::Vector2d::Zero(), 0.0,
                                       Eigen::Vector3d(0.25, 0.25, 1e-4).asDiagonal(),
                                       RelativeKind::kLoopClosure));
    }
    const SmootherSummary summary = smoother.Solve();
    EXPECT_NE(summary.termination, SmootherTermination::kFailed) << summary.message;
    return smoother.Estimate(previous)->position_en_m.norm();  // truth: back at the origin
  };
  const double open = run(false);
  const double closed = run(true);
  EXPECT_GT(open, 30.0);  // the bias really drifts
  EXPECT_LT(closed, 0.1 * open);
}

TEST(TrajectorySmoother, WindowDropsOldKeyframesButKeepsTheirEstimates) {
  SmootherOptions options;
  options.window_keyframes = 5;
  TrajectorySmoother smoother(options);
  int previous = smoother.AddKeyframe(0, Pose2D{});
  smoother.AddPositionPrior(previous, Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity());
  for (int k = 1; k < 12; ++k) {
    const int id = smoother.AddKeyframe(k, Pose2D{Eigen::Vector2d(0, 10.0 * k), 0});
    smoother.AddRelative(previous, id, Eigen::Vector2d(10, 0), 0,
                         Eigen::Vector3d(0.01, 0.01, 1e-4).asDiagonal(),
                         RelativeKind::kImageMotion);
    smoother.Solve();
    previous = id;
  }
  EXPECT_FALSE(smoother.InWindow(0));
  EXPECT_TRUE(smoother.InWindow(11));
  ASSERT_TRUE(smoother.Estimate(0));
  EXPECT_NEAR(smoother.Estimate(11)->position_en_m.y(), 110.0, 0.5);
  // A factor to a dropped keyframe is refused, not silently kept.
  EXPECT_FALSE(smoother.AddRelative(0, 11, Eigen::Vector2d(110, 0), 0, Eigen::Matrix3d::Identity(),
                                    RelativeKind::kLoopClosure));
}

}  // namespace
}  // namespace aeroasis
