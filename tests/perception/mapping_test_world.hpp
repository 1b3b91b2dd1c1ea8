#pragma once
// A small simulated survey for the mosaic and terrain tests: the simulated aerobot flies over
// generated desert (edited by the test: a landmark, a hill), its navigation camera renders what it
// sees, and the navigation pipeline (GPS allowed) turns each frame into a FrameReport -- the same
// inputs `aeroasis replay` gives the mosaic and the terrain. Everything is built in code and runs
// in a few seconds.
#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/perception/frame_pose.hpp"
#include "aeroasis/perception/visual_navigator.hpp"
#include "aeroasis/sim/scenario_world.hpp"
#include "aeroasis/sim/simulated_aerobot.hpp"
#include "aeroasis/sim/terrain.hpp"

namespace aeroasis::testing {

// 1.2 km of generated desert, 120 m below the aerobot, a light westerly; a 400x300 camera (about
// 0.28 m a pixel on the ground).
inline std::string MappingScenarioYaml(double relief_m, double gps_noise_m) {
  return "name: mapping-test\nvehicle: jpl-field-aerobot\nseed: 11\n"
         "origin: {lat_deg: 34.6, lon_deg: -117.38, alt_m: 850}\n"
         "start: {alt_m: 970, heading_deg: 90, airspeed_mps: 8}\n"
         "terrain: {source: generated, style: mojave, seed: 6, extent_m: 1200, resolution_m: 1.0, "
         "base_elevation_m: 850, relief_m: " +
         std::to_string(relief_m) +
         "}\n"
         "wind: {mean_speed_mps: 2, from_direction_deg: 250, gust_stddev_mps: 0.2}\n"
         "sensors: {gps_noise_m: " +
         std::to_string(gps_noise_m) +
         ", gps_dropout_rate_per_s: 0}\n"
         "cameras:\n  navigation: {width_px: 400, height_px: 300, hfov_deg: 50}\n"
         "  science: {width_px: 160, height_px: 120}\n";
}

struct MappingFrame {
  CapturedImage image;
  FrameReport report;
  TrueVehicleState truth;
};

struct MappingRun {
  LocalFrame frame{GeoPoint{}};
  std::shared_ptr<const Terrain> terrain;
  VisualNavigatorOptions options;
  std::vector<MappingFrame> frames;
  std::vector<TrajectoryPoint> trajectory;  // smoothed, after the last frame
};

struct SurveySpec {
  int frames = 24;
  double relief_m = 5;
  double gps_noise_m = 0.5;
  // A second line back west, 50 m north of the first, after this many frames (0: one line).
  int turn_after_frames = 11;
  std::function<void(Terrain&)> edit_terrain;
};

// Flies the survey east then back west and runs the navigator over its frames.
inline MappingRun FlySurvey(const SurveySpec& spec) {
  MappingRun run;
  auto scenario =
      ParseScenarioWorld(MappingScenarioYaml(spec.relief_m, spec.gps_noise_m), "mapping");
  EXPECT_TRUE(scenario) << scenario.error().message;
  if (!scenario) return run;
  run.frame = LocalFrame(scenario->origin, scenario->body);
  auto terrain = MakeTerrain(scenario->terrain, run.frame, "mapping");
  EXPECT_TRUE(terrain) << terrain.error().message;
  if (!terrain) return run;
  if (spec.edit_terrain) spec.edit_terrain(*terrain);
  run.terrain = std::make_shared<const Terrain>(std::move(*terrain));
  auto vehicle = SimulatedAerobot::FromScenario(*scenario, run.terrain);
  EXPECT_TRUE(vehicle) << vehicle.error().message;
  if (!vehicle) return run;
  SimulatedAerobot& v = **vehicle;
  const auto go = [&](double east, double north) {
    GeoPoint target = run.frame.ToGeo(Eigen::Vector3d(east, north, 0));
    target.alt_m = 0;  // keep the altitude
    EXPECT_TRUE(v.GoTo({target, 8}).accepted);
  };
  go(2000, 0);
  run.options.motion.tilt_prior_sigma_deg = 0.3;  // the simulated inclinometers
  auto nav = VisualNavigator::Create(run.frame, run.options);
  EXPECT_TRUE(nav) << nav.error().message;
  if (!nav) return run;
  for (int k = 0; k < spec.frames; ++k) {
    if (spec.turn_after_frames > 0 && k == spec.turn_after_frames) go(-2000, 50);
    v.AdvanceTo(2.0 * k);
    auto image = v.Capture(CameraId::kNavigation);
    EXPECT_TRUE(image) << image.error().message;
    if (!image) continue;
    auto report = nav->ProcessFrame(*image, v.GetTelemetry());
    EXPECT_TRUE(report) << report.error().message;
    if (!report) continue;
    run.frames.push_back({std::move(*image), std::move(*report), v.truth()});
  }
  run.trajectory = nav->Trajectory();
  return run;
}

// The frame's pose as the navigator knew it, with the smoothed trajectory applied.
inline FramePose PoseOf(const MappingRun& run, std::size_t i) {
  auto pose = FramePoseFromReport(run.frames[i].image, run.frames[i].report, run.options);
  EXPECT_TRUE(pose) << pose.error().message;
  FramePose p = pose ? *pose : FramePose{};
  if (i < run.trajectory.size()) ApplyTrajectoryPoint(run.trajectory[i], &p);
  return p;
}

}  // namespace aeroasis::testing
