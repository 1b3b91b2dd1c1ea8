// Image-based motion estimation against the truth of a simulated flight: the simulated aerobot
// renders its navigation camera over generated terrain, and each registered pair's metric
// displacement, heading change and height ratio are compared with what really happened.
#include "aeroasis/perception/motion_estimation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/perception/image_registration.hpp"
#include "aeroasis/sim/scenario_world.hpp"
#include "aeroasis/sim/simulated_aerobot.hpp"

namespace aeroasis {
namespace {

// A small world (1.2 km of generated desert) and a small camera keep a 20-frame flight well under
// a second.
constexpr const char* kScenario = R"(name: ibme-test
vehicle: jpl-field-aerobot
seed: 5
origin: {lat_deg: 34.6, lon_deg: -117.38, alt_m: 850}
start: {alt_m: 970, heading_deg: 60, airspeed_mps: 8}
terrain: {source: generated, style: mojave, seed: 3, extent_m: 1200, resolution_m: 1.5, base_elevation_m: 850, relief_m: 5}
wind: {mean_speed_mps: 3, from_direction_deg: 250, gust_stddev_mps: 0.3}
cameras:
  navigation: {width_px: 400, height_px: 300, hfov_deg: 50}
  science: {width_px: 160, height_px: 120}
)";

struct SimFrame {
  CapturedImage image;
  Telemetry telemetry;
  TrueVehicleState truth;
};

// Flies toward a point off the start heading (so the flight turns, then runs straight), climbing
// when asked, and captures a frame every 2 s.
std::vector<SimFrame> FlySimulatedFlight(int frames, double climb_m) {
  auto scenario = ParseScenarioWorld(kScenario, "ibme-test");
  EXPECT_TRUE(scenario) << scenario.error().message;
  const LocalFrame frame(scenario->origin, scenario->body);
  auto terrain = MakeTerrain(scenario->terrain, frame, "ibme-test");
  EXPECT_TRUE(terrain) << terrain.error().message;
  auto vehicle = SimulatedAerobot::FromScenario(
      *scenario, std::make_shared<const Terrain>(std::move(*terrain)));
  EXPECT_TRUE(vehicle) << vehicle.error().message;
  SimulatedAerobot& v = **vehicle;
  GeoPoint target = frame.ToGeo(Eigen::Vector3d(500, 100, 0));
  target.alt_m = 0;  // keep the altitude
  EXPECT_TRUE(v.GoTo({target, 8}).accepted);
  if (climb_m > 0) {
    EXPECT_TRUE(v.ChangeAltitude({970 + climb_m, 2.0}).accepted);
  }
  std::vector<SimFrame> out;
  for (int k = 0; k < frames; ++k) {
    v.AdvanceTo(2.0 * k);
    auto image = v.Capture(CameraId::kNavigation);
    EXPECT_TRUE(image) << image.error().message;
    out.push_back({std::move(*image), v.GetTelemetry(), v.truth()});
  }
  return out;
}

// What the vehicle knows of the camera: its mounting and its own (noisy) inclinometers.
ViewGeometry ViewOf(const SimFrame& f) {
  ViewGeometry view;
  view.intrinsics = *f.image.metadata.intrinsics;
  view.rotation_body_from_camera = f.image.metadata.rotation_body_from_camera;
  view.pitch_deg = f.telemetry.sensors.inclinometer_pitch_deg.value_or(0);
  view.roll_deg = f.telemetry.sensors.inclinometer_roll_deg.value_or(0);
  return view;
}

// The simulated inclinometers are good to 0.3 degrees.
MotionEstimationOptions SimOptions() {
  MotionEstimationOptions o;
  o.tilt_prior_sigma_deg = 0.3;
  return o;
}

struct PairResult {
  GroundMotion motion;
  Eigen::Vector2d true_displacement_level_m;
  double true_heading_change_deg;
  double true_height_ratio;
};

std::vector<PairResult> EstimateAll(const std::vector<SimFrame>& flight) {
  RegistrationOptions registration;
  std::vector<FrameKeypoints> keypoints;
  for (const auto& f : flight) {
    auto k = ExtractKeypoints(f.image.image, registration);
    EXPECT_TRUE(k) << k.error().message;
    keypoints.push_back(std::move(*k));
  }
  std::vector<PairResult> out;
  for (std::size_t i = 1; i < flight.size(); ++i) {
    const SimFrame& a = flight[i - 1];
    const SimFrame& b = flight[i];
    const Registration r = RegisterFrames(keypoints[i - 1], keypoints[i], registration);
    EXPECT_TRUE(r.accepted()) << "pair " << i << ": " << r.reason;
    if (!r.accepted()) continue;
    auto m = EstimateGroundMotion(r, ViewOf(a), ViewOf(b), *a.telemetry.sensors.laser_height_agl_m,
                                  SimOptions());
    EXPECT_TRUE(m) << m.error().message;
    if (!m) continue;
    const Eigen::Vector2d d_en = (b.truth.position_enu_m - a.truth.position_enu_m).head<2>();
    out.push_back({*m, EnFromLevel(a.truth.attitude.yaw_deg).transpose() * d_en,
                   WrapDeg180(b.truth.attitude.yaw_deg - a.truth.attitude.yaw_deg),
                   b.truth.height_agl_m / a.truth.height_agl_m});
  }
  return out;
}

TEST(ImageMotion, EachPairMatchesTheTrueDisplacementAndHeadingChange) {
  const auto flight = FlySimulatedFlight(12, 0);
  const auto pairs = EstimateAll(flight);
  ASSERT_EQ(pairs.size(), flight.size() - 1);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const PairResult& p = pairs[i];
    const double error = (p.motion.displacement_level_m - p.true_displacement_level_m).norm();
    // The inclinometers' 0.3 degrees at 120 m move each frame's ground point by about 0.6 m:
    // that, not the registration, bounds a single pair.
    EXPECT_LT(error, 0.12 * p.true_displacement_level_m.norm()) << "pair " << i + 1;
    EXPECT_NEAR(p.motion.heading_change_deg, p.true_heading_change_deg, 0.6) << "pair " << i + 1;
    // The reported uncertainty covers the error.
    const double sigma = std::sqrt(p.motion.covariance.topLeftCorner<2, 2>().trace());
    EXPECT_LT(error, 3 * sigma) << "pair " << i + 1;
  }
}

TEST(ImageMotion, DeadReckonedImageTrackDriftsLessThanTwoPercentOfDistance) {
  const auto flight = FlySimulatedFlight(20, 0);
  const auto pairs = EstimateAll(flight);
  ASSERT_EQ(pairs.size(), flight.size() - 1);
  // Chain the pairs from the true start pose: heading by the measured changes, position by the
  // measured displacements, as navigation without GPS or compass would.
  Eigen::Vector2d position = flight.front().truth.position_enu_m.head<2>();
  double heading = flight.front().truth.attitude.yaw_deg;
  double distance = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    position += pairs[i].motion.DisplacementEn(heading);
    heading += pairs[i].motion.heading_change_deg;
    distance += (flight[i + 1].truth.position_enu_m - flight[i].truth.position_enu_m).norm();
  }
  const double drift = (position - flight.back().truth.position_enu_m.head<2>()).norm();
  EXPECT_GT(distance, 250.0);
  EXPECT_LT(drift, 0.02 * distance) << "drift " << drift << " m over " << distance << " m";
  EXPECT_NEAR(WrapDeg180(heading - flight.back().truth.attitude.yaw_deg), 0.0, 2.0);
}

TEST(ImageMotion, HeightRatioFollowsAClimbWithoutAnAltimeter) {
  const auto flight = FlySimulatedFlight(10, 200);
  const auto pairs = EstimateAll(flight);
  ASSERT_EQ(pairs.size(), flight.size() - 1);
  double carried = flight.front().truth.height_agl_m;
  for (const PairResult& p : pairs) {
    EXPECT_NEAR(p.motion.height_ratio, p.true_height_ratio, 0.01);
    carried *= p.motion.height_ratio;
  }
  // The climb is real (about 2 m/s) and the carried height follows it.
  EXPECT_GT(flight.back().truth.height_agl_m - flight.front().truth.height_agl_m, 20.0);
  EXPECT_NEAR(carried / flight.back().truth.height_agl_m, 1.0, 0.03);
}

TEST(ImageMotion, RefusesARejectedRegistrationAndANonPositiveHeight) {
  Registration rejected;
  rejected.status = RegistrationStatus::kTooFewInliers;
  rejected.reason = "orb: too few inliers";
  ViewGeometry view;
  view.intrinsics = {320, 240, 300, 300, 159.5, 119.5};
  auto m = EstimateGroundMotion(rejected, view, view, 100);
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("rejected"), std::string::npos) << m.error().message;

  Registration accepted;
  accepted.status = RegistrationStatus::kAccepted;
  auto h = EstimateGroundMotion(accepted, view, view, -5);
  ASSERT_FALSE(h);
  EXPECT_NE(h.error().message.find("height"), std::string::npos) << h.error().message;
}

TEST(ImageMotion, GroundRayOfTheImageCentreOfANadirCameraPointsStraightDown) {
  ViewGeometry view;
  view.intrinsics = {321, 241, 300, 300, 160, 120};
  // Nadir camera, image top forward (see CameraModel::DownLooking).
  view.rotation_body_from_camera.col(0) = Eigen::Vector3d(0, -1, 0);
  view.rotation_body_from_camera.col(1) = Eigen::Vector3d(-1, 0, 0);
  view.rotation_body_from_camera.col(2) = Eigen::Vector3d(0, 0, -1);
  const auto centre = GroundRayAtUnitHeight(view, {160, 120});
  ASSERT_TRUE(centre);
  EXPECT_NEAR(centre->norm(), 0.0, 1e-12);
  // A pixel above the centre is ahead; one to the right is to the right (negative left).
  EXPECT_GT(GroundRayAtUnitHeight(view, {160, 20})->x(), 0.3);
  EXPECT_LT(GroundRayAtUnitHeight(view, {260, 120})->y(), -0.3);
  // Nose up by 10 degrees turns the belly, and the camera on it, to look ahead of the nadir.
  view.pitch_deg = 10;
  EXPECT_NEAR(GroundRayAtUnitHeight(view, {160, 120})->x(), std::tan(DegToRad(10)), 1e-9);
}

}  // namespace
}  // namespace aeroasis
