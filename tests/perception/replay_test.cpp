// The navigation pipeline over the real recorded flights (../shared/data/aerial), GPS-denied, end
// to end through the ReplayVehicle as `aeroasis replay --gps-denied` runs it; and bad recordings:
// a corrupt JPEG is skipped by name, a truncated poses.csv is refused naming the line.
//
// The whole-flight figures are the benchmark's (bench/perception_ibme.cpp); to stay within a unit
// test's time these runs take the first part of each flight -- chosen to include what makes the
// flight hard: Seneca's first turnaround, Caliterra's climb and first turns, Brighton's switch to
// its second line -- with the default pipeline and fewer loop-closure attempts.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/perception/visual_navigator.hpp"
#include "aeroasis/vehicle/replay_vehicle.hpp"
#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

struct ReplayRun {
  std::vector<FrameReport> reports;
  std::vector<TrajectoryPoint> trajectory;
  std::vector<std::string> skipped;
  std::vector<Eigen::Vector2d> gps_en;
  double distance_m = 0;
  double mean_error_m = 0;
  int registered = 0;
};

VisualNavigatorOptions FastOptions(double fx_px, int width, int height, bool stabilized) {
  VisualNavigatorOptions o;
  o.gps_denied = true;
  o.camera_stabilized = stabilized;
  o.motion.tilt_prior_sigma_deg = stabilized ? 1.0 : 3.0;
  // Fine SIFT (the last resort on Seneca's faintest fields) costs a few hundred ms a frame.
  o.registration.fine_sift_fallback = false;
  o.max_loop_closures_per_frame = 1;
  o.max_loop_closures_when_coasting = 2;
  o.loop_closure_orb_only_when_tracked = true;
  CameraIntrinsics k;
  k.width_px = width;
  k.height_px = height;
  k.fx_px = k.fy_px = fx_px;
  k.cx_px = (width - 1) / 2.0;
  k.cy_px = (height - 1) / 2.0;
  o.intrinsics = k;
  return o;
}

// The replay loop of `aeroasis replay`: frames in time order, unusable ones reported and skipped.
// Frames [skip_first, skip_last] are left out, as if the camera had not fired (an imaging gap).
ReplayRun Replay(ReplayVehicle& vehicle, const VisualNavigatorOptions& options,
                 std::size_t max_frames = 0, int skip_first = -1, int skip_last = -1) {
  ReplayRun run;
  auto nav = VisualNavigator::Create(vehicle.frame(), options);
  EXPECT_TRUE(nav) << nav.error().message;
  if (!nav) return run;
  const std::size_t frames =
      max_frames > 0 ? std::min(max_frames, vehicle.frame_count()) : vehicle.frame_count();
  for (std::size_t i = 0; i < frames; ++i) {
    if (static_cast<int>(i) >= skip_first && static_cast<int>(i) <= skip_last) continue;
    vehicle.AdvanceTo(vehicle.FrameTime(i));
    auto image = vehicle.Capture(CameraId::kNavigation);
    if (!image) {
      run.skipped.push_back(image.error().message);
      continue;
    }
    auto report = nav->ProcessFrame(*image, vehicle.GetTelemetry());
    if (!report) {
      run.skipped.push_back(report.error().message);
      continue;
    }
    if (report->registered) ++run.registered;
    run.reports.push_back(std::move(*report));
    run.gps_en.push_back(vehicle.frame().ToEnu(vehicle.FramePosition(i)).head<2>());
  }

  run.trajectory = nav->Trajectory();
  double sum = 0;
  for (std::size_t i = 0; i < run.trajectory.size(); ++i) {
    sum += (run.trajectory[i].position_enu_m.head<2>() - run.gps_en[i]).norm();
    if (i > 0) run.distance_m += (run.gps_en[i] - run.gps_en[i - 1]).norm();
  }
  if (!run.trajectory.empty()) run.mean_error_m = sum / static_cast<double>(run.trajectory.size());
  return run;
}

void ExpectWellFormed(const ReplayRun& run, std::size_t frames) {
  ASSERT_EQ(run.trajectory.size(), frames);
  ASSERT_EQ(run.reports.size(), frames);
  for (std::size_t i = 0; i < frames; ++i) {
    const TrajectoryPoint& p = run.trajectory[i];
    EXPECT_TRUE(p.position_enu_m.allFinite()) << p.frame_name;
    EXPECT_TRUE(IsValidLatLon(p.position.lat_deg, p.position.lon_deg)) << p.frame_name;
    EXPECT_EQ(p.frame_name, run.reports[i].frame_name);
    if (i > 0) {
      EXPECT_GE(p.t, run.trajectory[i - 1].t);
    }
  }
  // The first two frames have GPS: the smoothed start stays within a few of the fixes' 3 m sigmas
  // of where GPS put it.
  EXPECT_LT((run.trajectory.front().position_enu_m.head<2>() - run.gps_en.front()).norm(), 9.0);
  EXPECT_TRUE(run.reports[0].gps_used && run.reports[1].gps_used);
  for (std::size_t i = 2; i < frames; ++i) EXPECT_FALSE(run.reports[i].gps_used) << i;
}

TEST(Replay, SenecaRunsEndToEndGpsDeniedAndCoastsThroughItsTurnarounds) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  auto vehicle = ReplayVehicle::Open(testing::SharedDataPath("aerial/seneca_a"));
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  // The first NE line and the first turnaround.
  VisualNavigatorOptions options = FastOptions(694, 1000, 750, false);
  // Links to the frame before the previous one (closure candidates within the footprint) steady
  // the line.
  options.max_loop_closures_per_frame = 2;
  options.use_compass = false;  // Seneca's "yaw" is the GPS course: GPS, so denied too
  // The coasting itself is under test: with place recognition (the default) the first frame
  // after the turnaround is found by appearance over IMG_0477 and tracked again at once.
  options.place_recognition = false;
  const ReplayRun run = Replay(*vehicle, options, 10);
  EXPECT_TRUE(run.skipped.empty());
  ExpectWellFormed(run, 10);
  EXPECT_GE(run.registered, 6);
  // Along the first line (frames 0-8) the track follows GPS to within some per cent of the
  // distance. Not better here: on a straight line the IBME scale (the nominal focal length and
  // the autopilot's height) cannot be told from the wind until the first turn; the whole
  // flight's figure (about 1 %) is the benchmark's.
  double error_m = 0;
  double distance_m = 0;
  for (std::size_t i = 0; i <= 8; ++i) {
    error_m += (run.trajectory[i].position_enu_m.head<2>() - run.gps_en[i]).norm() / 9.0;
    if (i > 0) distance_m += (run.gps_en[i] - run.gps_en[i - 1]).norm();
  }
  EXPECT_GT(distance_m, 200.0);
  // Measured 5.6 % (13.4 m over 240 m; the whole flight is at 0.29 %): the floor is twice that.
  EXPECT_LT(error_m, 0.112 * distance_m) << error_m << " m mean over " << distance_m << " m";
  // The turnaround (a 134 m jump between IMG_0482 and IMG_0483) has no overlap: that frame is
  // not registered to its predecessor and the solution says it is not tracking.
  EXPECT_FALSE(run.reports[9].registration.accepted());
  EXPECT_NE(run.reports[9].solution.status, NavigationStatus::kTracked);
  EXPECT_GT(run.reports[9].solution.seconds_since_tracked, 10.0);
}

TEST(Replay, SenecaRegistersItsFaintPairAroundTheChainOfOtherRegistrations) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  auto vehicle = ReplayVehicle::Open(testing::SharedDataPath("aerial/seneca_a"));
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  // The default pipeline (as the benchmark runs it) through the first turnaround and onto the
  // second line. IMG_0483 -> IMG_0484 overlaps, but over bare soil no unguided tier finds more
  // than 5 inliers. Loop closures place both frames (IMG_0479 -> IMG_0483, IMG_0476 ->
  // IMG_0484), and the registrations between those keyframes compose into a prediction of
  // the pair; matched around it, the pair registers.
  VisualNavigatorOptions options;
  options.gps_denied = true;
  options.use_compass = false;
  options.intrinsics = FastOptions(694, 1000, 750, false).intrinsics;
  ASSERT_TRUE(options.guided_reregistration);  // the default
  const ReplayRun run = Replay(*vehicle, options, 11);
  ExpectWellFormed(run, 11);
  const FrameReport& r = run.reports[10];
  ASSERT_TRUE(r.registration.accepted()) << r.registration.reason;
  EXPECT_TRUE(r.registration.guided);
  EXPECT_GE(r.registration.inliers, 12);
  ASSERT_TRUE(r.motion);
  // A true registration: the motion agrees with the recorded GPS step (57.5 m, heading change
  // about 17 deg) in direction, and in length up to the IBME scale (about 0.92 here).
  const Eigen::Vector2d gps_step = run.gps_en[10] - run.gps_en[9];
  const Eigen::Vector2d step = r.motion->DisplacementEn(run.trajectory[9].heading_deg);
  EXPECT_NEAR(step.norm() / gps_step.norm(), 1.0, 0.15) << step.norm();
  EXPECT_NEAR(WrapDeg180(HeadingDegOf(step) - HeadingDegOf(gps_step)), 0.0, 8.0);
  EXPECT_NEAR(r.motion->heading_change_deg, 17.0, 8.0);
}

// A tracked frame's loop closure that unguided ORB rejects is registered around the homography
// its chain of stored registrations predicts, and the faint pair IMG_0483 -> IMG_0484 registers
// whichever way the closure IMG_0477 -> IMG_0479 in its chain was found: guided ORB finds that
// closure with fewer inliers than unguided coarse SIFT did, which put the prediction through it 98
// px off the faint pair's fit (beyond the 80 px bound) while the chain along the line stays within
// 20 px; the least-variance chain takes the line.
TEST(Replay, SenecaClosesTrackedLoopsAroundTheirPredictionAndItsFaintPairSurvivesTheChange) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  VisualNavigatorOptions options;
  options.gps_denied = true;
  options.use_compass = false;
  options.intrinsics = FastOptions(694, 1000, 750, false).intrinsics;
  ASSERT_TRUE(options.guided_closures_when_tracked);  // the default
  for (const bool guided : {true, false}) {
    SCOPED_TRACE(guided ? "guided closures" : "unguided closures");
    auto vehicle = ReplayVehicle::Open(testing::SharedDataPath("aerial/seneca_a"));
    ASSERT_TRUE(vehicle) << vehicle.error().message;
    options.guided_closures_when_tracked = guided;
    const ReplayRun run = Replay(*vehicle, options, 11);
    ExpectWellFormed(run, 11);
    int guided_closures = 0;
    for (std::size_t i = 0; i < run.reports.size(); ++i) {
      for (const LoopClosureReport& c : run.reports[i].closures) {
        if (!c.registration.guided) continue;
        ++guided_closures;
        EXPECT_TRUE(run.reports[i].registered) << i;  // only a tracked frame's
        EXPECT_GE(c.inliers, options.registration.min_inliers) << i;
        // A true closure: the direction of the motion from the older keyframe agrees with GPS.
        const auto j = static_cast<std::size_t>(c.keyframe_id);
        const Eigen::Vector2d gps = run.gps_en[i] - run.gps_en[j];
        const Eigen::Vector2d step = c.motion.DisplacementEn(run.trajectory[j].heading_deg);
        EXPECT_NEAR(WrapDeg180(HeadingDegOf(step) - HeadingDegOf(gps)), 0.0, 8.0) << i;
      }
    }
    if (guided) {
      // IMG_0477 -> IMG_0479 (guided ORB) and IMG_0478 -> IMG_0480 (guided coarse SIFT).
      EXPECT_GE(guided_closures, 2);
    } else {
      EXPECT_EQ(guided_closures, 0);
    }
    const FrameReport& faint = run.reports[10];
    ASSERT_TRUE(faint.registration.accepted()) << faint.registration.reason;
    EXPECT_TRUE(faint.registration.guided);
    ASSERT_TRUE(faint.motion);
    const Eigen::Vector2d gps_step = run.gps_en[10] - run.gps_en[9];
    const Eigen::Vector2d step = faint.motion->DisplacementEn(run.trajectory[9].heading_deg);
    EXPECT_NEAR(step.norm() / gps_step.norm(), 1.0, 0.15) << step.norm();
    EXPECT_NEAR(WrapDeg180(HeadingDegOf(step) - HeadingDegOf(gps_step)), 0.0, 8.0);
  }
}

// The recovery after an imaging gap, on real frames: Seneca A without IMG_0499 ..
// IMG_0510 has an 82 s gap after IMG_0498 (south-west bound at the end of the third line); the
// aircraft turned unseen and IMG_0511 .. IMG_0513 fly south-east back over the second and first
// lines. Dead reckoning through the turn puts IMG_0511 about 1 km off (9 % mean error over the
// flight without the recovery), far outside where loop closures are looked for; the place index
// finds IMG_0491/IMG_0492 by appearance, the registration verifies it, and the estimate is
// re-anchored. Requirement: mean error <= 2 % of the distance, every frame estimated; measured
// 0.52 % (bench/perception_ibme's seneca_a_gap82s), and the floor is twice that.
TEST(Replay, SenecaRecoversAfterAnImagingGapOverGroundItHadImaged) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  auto vehicle = ReplayVehicle::Open(testing::SharedDataPath("aerial/seneca_a"));
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  ASSERT_EQ(vehicle->frame_count(), 40u);
  ASSERT_GT(vehicle->FrameTime(37) - vehicle->FrameTime(24), 60.0);
  VisualNavigatorOptions options;  // the default pipeline, as `aeroasis replay` runs it
  options.gps_denied = true;
  options.use_compass = false;
  options.intrinsics = FastOptions(694, 1000, 750, false).intrinsics;
  ASSERT_TRUE(options.place_recognition);  // the default
  const ReplayRun run = Replay(*vehicle, options, 0, 25, 36);
  ExpectWellFormed(run, 28);
  const FrameReport& after_gap = run.reports[25];
  ASSERT_EQ(after_gap.frame_name, "IMG_0511.jpg");
  EXPECT_TRUE(after_gap.relocalized);
  EXPECT_GE(after_gap.place_matches, 1);
  // Back within a few GPS sigmas of the truth right at the frame (causal), and after smoothing.
  EXPECT_LT((after_gap.solution.position_enu_m.head<2>() - run.gps_en[25]).norm(), 25.0);
  EXPECT_LT((run.trajectory.back().position_enu_m.head<2>() - run.gps_en.back()).norm(), 25.0);
  EXPECT_LT(run.mean_error_m, 0.0104 * run.distance_m)
      << run.mean_error_m << " m mean over " << run.distance_m << " m";
}

TEST(Replay, CaliterraRunsEndToEndGpsDeniedWithoutAnAltimeter) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/caliterra");
  auto vehicle = ReplayVehicle::Open(testing::SharedDataPath("aerial/caliterra"));
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  // The climb and the first turns of the spiral.
  const VisualNavigatorOptions options = FastOptions(726, 1000, 750, false);
  const ReplayRun run = Replay(*vehicle, options, 16);
  EXPECT_TRUE(run.skipped.empty());
  ExpectWellFormed(run, 16);
  EXPECT_GE(run.registered, 13);
  // Each loop closure is reported with the older keyframe it links to: never the predecessor
  // (that link is the consecutive registration) nor a later frame.
  int closures = 0;
  for (std::size_t i = 0; i < run.reports.size(); ++i) {
    const FrameReport& r = run.reports[i];
    ASSERT_EQ(r.closures.size(), static_cast<std::size_t>(r.loop_closures)) << i;
    for (const LoopClosureReport& c : r.closures) {
      EXPECT_LT(c.keyframe_id + 1, static_cast<int>(i)) << i;
      EXPECT_GE(c.inliers, options.registration.min_inliers) << i;
    }
    closures += r.loop_closures;
  }
  // The orbit overlaps itself from frame to frame: closures fire on most frames.
  EXPECT_GE(closures, 8);
  // No altimeter: the height comes from the first GPS baseline and is carried by the image
  // scale from frame to frame, so it is there for every registered frame.
  for (std::size_t i = 1; i < run.reports.size(); ++i) {
    EXPECT_GT(run.reports[i].height_agl_m, 10.0) << i;
  }
  // The scale rests on one GPS baseline of 14 m between fixes good to a few metres, so this
  // flight's GPS-denied error is several per cent of the distance, most of it made in the climb:
  // measured 3.3 % (4.26 m over about 128 m), the floor is twice that.
  EXPECT_LT(run.mean_error_m, 0.07 * run.distance_m) << run.mean_error_m << " m mean";
}

TEST(Replay, BrightonBeachRunsEndToEndGpsDeniedAndRejectsItsWrongCompass) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  auto vehicle = ReplayVehicle::Open(testing::SharedDataPath("aerial/brighton_beach"));
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  // The forest line and the switch to the second line.
  const ReplayRun run = Replay(*vehicle, FastOptions(585, 1000, 562, true), 9);
  EXPECT_TRUE(run.skipped.empty());
  ExpectWellFormed(run, 9);
  EXPECT_GE(run.registered, 7);
  // On the second line the recorded yaw is 180 degrees from what the images show (the frames do
  // not turn): the filter rejects it rather than flipping the track.
  int compass_rejections = 0;
  for (const auto& r : run.reports) {
    for (const auto& note : r.notes) {
      if (note.find("compass") != std::string::npos && note.find("rejected") != std::string::npos) {
        ++compass_rejections;
      }
    }
  }
  EXPECT_GE(compass_rejections, 3);
  // Measured 2.2 % (2.63 m over about 122 m; the whole flight 1.37 %): the floor is twice that.
  EXPECT_LT(run.mean_error_m, 0.045 * run.distance_m) << run.mean_error_m << " m mean";
}

// A copy of the first frames of a flight in a scratch folder, to break on purpose.
class BrokenFlight : public ::testing::Test {
 protected:
  void SetUp() override { source_ = testing::SharedDataPath("aerial/brighton_beach"); }
  // Copies the header and `frames` rows of poses.csv from row `first` (1-based) with their
  // images. Brighton's second line (rows 7-12) is lawns and roads: quick to register.
  void CopyFrames(int first, int frames) {
    std::ifstream in(fs::path(source_) / "poses.csv");
    std::ofstream out(dir_ / "poses.csv");
    std::string line;
    for (int i = 0; i < first + frames && std::getline(in, line); ++i) {
      if (i > 0 && i < first) continue;
      out << line << "\n";
      if (i > 0) {
        const std::string name = line.substr(0, line.find(','));
        fs::copy_file(fs::path(source_) / name, dir_ / name);
      }
    }
  }
  std::string source_;
  testing::UniqueTempDir temp_{"replay"};
  fs::path dir_ = temp_.path();
};

TEST_F(BrokenFlight, CorruptJpegIsSkippedByNameAndTheRestIsNavigated) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  CopyFrames(8, 5);
  // Truncate the third frame in the middle of its entropy-coded data.
  const fs::path victim = dir_ / "DJI_0027.jpg";
  fs::resize_file(victim, fs::file_size(victim) / 2);
  auto vehicle = ReplayVehicle::Open(dir_.string());
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  const ReplayRun run = Replay(*vehicle, FastOptions(585, 1000, 562, true));
  ASSERT_EQ(run.skipped.size(), 1u);
  EXPECT_NE(run.skipped[0].find("DJI_0027.jpg"), std::string::npos) << run.skipped[0];
  EXPECT_EQ(run.trajectory.size(), 4u);
  for (const auto& p : run.trajectory) EXPECT_NE(p.frame_name, "DJI_0027.jpg");
  // The frame after the gap registers to the one before it (two steps apart, still overlapping).
  EXPECT_GE(run.registered, 2);
}

TEST_F(BrokenFlight, TruncatedPosesCsvIsRefusedNamingTheLine) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  CopyFrames(8, 4);
  // Cut the last row short, as a recorder stopped mid-write leaves it.
  const fs::path csv = dir_ / "poses.csv";
  std::string text;
  {
    std::ifstream in(csv);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  text.resize(text.size() - 40);
  std::ofstream(csv, std::ios::trunc) << text;
  auto vehicle = ReplayVehicle::Open(dir_.string());
  ASSERT_FALSE(vehicle);
  EXPECT_NE(vehicle.error().message.find("poses.csv: line 5"), std::string::npos)
      << vehicle.error().message;
}

TEST(Replay, FrameWithoutIntrinsicsIsRefusedByName) {
  const LocalFrame frame(GeoPoint{41.0, -83.3, 280});
  auto nav = VisualNavigator::Create(frame, VisualNavigatorOptions{});
  ASSERT_TRUE(nav);
  CapturedImage image;
  image.image.width = 64;
  image.image.height = 48;
  image.image.channels = 1;
  image.image.pixels.assign(64 * 48, 100);
  image.metadata.frame_name = "IMG_0474.jpg";
  auto report = nav->ProcessFrame(image, Telemetry{});
  ASSERT_FALSE(report);
  EXPECT_NE(report.error().message.find("IMG_0474.jpg"), std::string::npos);
  EXPECT_NE(report.error().message.find("intrinsics"), std::string::npos);
}

}  // namespace
}  // namespace aeroasis
