// Terrain structure from motion: on a simulated survey over a hill the elevation map follows the
// simulated terrain's true elevation; the statistical filter drops isolated points; slope and
// roughness of a known plane; the products parse; and on Brighton Beach's real flight the trees
// stand above the lawns and roads; the pairs' essential-matrix search stops once it could not
// find enough inliers to count.
#include "aeroasis/perception/terrain_reconstruction.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "aeroasis/vehicle/replay_vehicle.hpp"
#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"
#include "perception/mapping_test_world.hpp"
#include "terrain_pair_geometry.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::FlySurvey;
using testing::MappingRun;
using testing::PoseOf;

// A 25 m hill (Gaussian, 35 m wide) under the survey's first line.
const Eigen::Vector2d kHillEn(100, 10);
constexpr double kHillHeightM = 25;
constexpr double kHillSigmaM = 35;

void RaiseHill(Terrain& t) {
  for (int row = 0; row < t.rows(); ++row) {
    for (int col = 0; col < t.cols(); ++col) {
      const double d2 = (t.CellCentre(col, row) - kHillEn).squaredNorm();
      t.elevation(col, row) +=
          static_cast<float>(kHillHeightM * std::exp(-0.5 * d2 / (kHillSigmaM * kHillSigmaM)));
    }
  }
}

const MappingRun& HillSurvey() {
  static const MappingRun run = [] {
    testing::SurveySpec spec;
    spec.frames = 14;
    spec.turn_after_frames = 0;  // one line, east
    spec.gps_noise_m = 1.0;
    spec.edit_terrain = RaiseHill;
    return FlySurvey(spec);
  }();
  return run;
}

TerrainReconstructor Reconstruct(const MappingRun& run, TerrainOptions options = {}) {
  auto terrain = TerrainReconstructor::Create(run.frame, options);
  EXPECT_TRUE(terrain) << terrain.error().message;
  for (std::size_t i = 0; i < run.frames.size(); ++i) {
    const Registration& reg = run.frames[i].report.registration;
    auto r = terrain->AddFrame(run.frames[i].image.image, PoseOf(run, i),
                               i > 0 && reg.accepted() ? &reg.homography_b_from_a : nullptr);
    EXPECT_TRUE(r) << r.error().message;
  }
  auto s = terrain->Finish();
  EXPECT_TRUE(s) << s.error().message;
  return std::move(*terrain);
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(TerrainReconstruction, ElevationFollowsTheSimulatedTerrainOverAHill) {
  const MappingRun& run = HillSurvey();
  ASSERT_EQ(run.frames.size(), 14U);
  TerrainReconstructor terrain = Reconstruct(run);
  const TerrainSummary& s = terrain.summary();
  std::cout << TerrainSummaryJson(s) << "\n";
  ASSERT_GT(s.points, 1000);
  EXPECT_TRUE(s.bundle_adjusted) << s.bundle_termination;
  EXPECT_LT(s.reprojection_rms_after_px, 1.0);

  // Every filled cell against the true elevation at its centre.
  const ElevationGrid& g = terrain.elevation();
  std::vector<double> errors;
  double hill_top = -1e9;
  for (int row = 0; row < g.rows; ++row) {
    for (int col = 0; col < g.cols; ++col) {
      const float z = g.elevation_m[g.Index(col, row)];
      if (std::isnan(z)) continue;
      const Eigen::Vector2d c = g.CellCentre(col, row);
      errors.push_back(z - run.terrain->ElevationAt(c.x(), c.y()));
      if ((c - kHillEn).norm() < 5) hill_top = std::max(hill_top, static_cast<double>(z));
    }
  }
  ASSERT_GT(errors.size(), 300U);
  double mean = 0, sq = 0;
  for (double e : errors) {
    mean += e;
    sq += e * e;
  }
  mean /= static_cast<double>(errors.size());
  const double rms = std::sqrt(sq / static_cast<double>(errors.size()));
  std::vector<double> abs_errors;
  for (double e : errors) abs_errors.push_back(std::abs(e));
  std::nth_element(abs_errors.begin(), abs_errors.begin() + abs_errors.size() * 95 / 100,
                   abs_errors.end());
  const double p95 = abs_errors[abs_errors.size() * 95 / 100];
  std::cout << "elevation error over " << errors.size() << " cells of " << g.resolution_m
            << " m: mean " << mean << " m, RMS " << rms << " m, 95% within " << p95 << " m\n";
  RecordProperty("elevation_rms_m", std::to_string(rms));
  EXPECT_LT(std::abs(mean), 1.5);  // the datum: the cameras' altitude (GPS and baro)
  EXPECT_LT(rms, 2.0);
  EXPECT_LT(p95, 3.5);
  // The hill stands out by its true height: its top against the plains around it.
  const double true_top = run.terrain->ElevationAt(kHillEn.x(), kHillEn.y());
  EXPECT_NEAR(hill_top, true_top, 2.5);
  const double plains = run.terrain->ElevationAt(kHillEn.x() + 3 * kHillSigmaM, kHillEn.y());
  EXPECT_GT(hill_top - plains, 0.8 * kHillHeightM);
  // Slopes: the hill's flank is steepest about one sigma from its centre (about 23 degrees).
  if (const auto cell = g.CellOf(kHillEn.x() + kHillSigmaM, kHillEn.y())) {
    const float slope = g.slope_deg[g.Index(cell->first, cell->second)];
    if (!std::isnan(slope)) {
      EXPECT_NEAR(slope, 23.0, 10.0);
    }
  }
}

TEST(TerrainReconstruction, StatisticalFilterDropsIsolatedPoints) {
  Rng rng(5);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) points.emplace_back(i * 0.5, j * 0.5, rng.Normal(0, 0.05));
  const std::size_t ground = points.size();
  for (int k = 0; k < 12; ++k)
    points.emplace_back(rng.Uniform(0, 20), rng.Uniform(0, 20), 15.0 + k);
  const std::vector<bool> keep = StatisticalInliers(points, 16, 2.0);
  ASSERT_EQ(keep.size(), points.size());
  int ground_kept = 0, outliers_kept = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!keep[i]) continue;
    (i < ground ? ground_kept : outliers_kept)++;
  }
  EXPECT_EQ(outliers_kept, 0);
  EXPECT_GT(ground_kept, static_cast<int>(0.97 * ground));
}

TEST(TerrainReconstruction, GridSlopeAndRoughnessOfAKnownPlane) {
  // A plane rising 20 degrees towards the east, with 10 cm of scatter.
  Rng rng(2);
  std::vector<Eigen::Vector3d> points;
  const double rise = std::tan(20.0 * 3.14159265358979 / 180.0);
  for (int k = 0; k < 20000; ++k) {
    const double e = rng.Uniform(0, 50), n = rng.Uniform(0, 50);
    points.emplace_back(e, n, 100 + rise * e + rng.Normal(0, 0.1));
  }
  const ElevationGrid g = BuildElevationGrid(points, 2.0, 3);
  ASSERT_EQ(g.resolution_m, 2.0);
  ASSERT_GE(g.cols, 25);
  ASSERT_GE(g.rows, 25);
  std::vector<double> slope, rough;
  for (int row = 1; row < g.rows - 1; ++row) {
    for (int col = 1; col < g.cols - 1; ++col) {
      const std::size_t i = g.Index(col, row);
      ASSERT_FALSE(std::isnan(g.elevation_m[i]));
      const Eigen::Vector2d c = g.CellCentre(col, row);
      EXPECT_NEAR(g.elevation_m[i], 100 + rise * c.x(), 0.4);
      slope.push_back(g.slope_deg[i]);
      rough.push_back(g.roughness_m[i]);
    }
  }
  std::sort(slope.begin(), slope.end());
  std::sort(rough.begin(), rough.end());
  EXPECT_NEAR(slope[slope.size() / 2], 20.0, 1.0);
  EXPECT_NEAR(rough[rough.size() / 2], 0.1, 0.02);
  // The density rule: about four points a cell.
  const ElevationGrid automatic = BuildElevationGrid(points, 0, 1);
  EXPECT_NEAR(20000.0 / automatic.filled_cells(), 4.0, 1.0);
}

TEST(TerrainReconstruction, ProductsParseAndAgree) {
  const MappingRun& run = HillSurvey();
  TerrainOptions options;
  options.max_side_px = 300;  // quicker; the products are what is checked here
  TerrainReconstructor terrain = Reconstruct(run, options);
  const testing::UniqueTempDir tmp("terrain_products");
  const fs::path& dir = tmp.path();
  ASSERT_TRUE(terrain.WriteProducts(dir.string()));
  const TerrainSummary& s = terrain.summary();
  ASSERT_GT(s.points, 100);

  // The PLY: a binary header naming the vertex count, then 15 bytes a vertex.
  const std::string ply = ReadText(dir / "terrain.ply");
  const auto end = ply.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  const std::string header = ply.substr(0, end);
  EXPECT_EQ(header.rfind("ply\n", 0), 0U);
  EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(header.find("element vertex " + std::to_string(s.points) + "\n"), std::string::npos);
  EXPECT_EQ(ply.size() - (end + 11), static_cast<std::size_t>(s.points) * 15);
  // The first vertex is one of the points.
  float xyz[3];
  std::memcpy(xyz, ply.data() + end + 11, sizeof(xyz));
  const auto points = terrain.Points();
  EXPECT_NEAR(xyz[0], points[0].x(), 1e-3);
  EXPECT_NEAR(xyz[2], points[0].z(), 1e-3);

  // The grid CSV: one row per filled cell.
  std::ifstream csv(dir / "terrain_grid.csv");
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(line, "east_m,north_m,lat_deg,lon_deg,elevation_m,slope_deg,roughness_m,points");
  int rows = 0;
  while (std::getline(csv, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    ASSERT_GE(cells.size(), 5U) << line;
    const double e = std::stod(cells[0]), n = std::stod(cells[1]), z = std::stod(cells[4]);
    const auto expected = terrain.elevation().ElevationAt(e, n);
    ASSERT_TRUE(expected);
    EXPECT_NEAR(z, *expected, 1e-3);
    ++rows;
  }
  EXPECT_EQ(rows, s.grid_filled_cells);
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "terrain.json"));
  EXPECT_EQ(j["grid"]["cols"], s.grid_cols);
  EXPECT_EQ(j["summary"]["points"], s.points);
  EXPECT_TRUE(fs::file_size(dir / "terrain_elevation.png") > 100);
}

TEST(TerrainReconstruction, RefusesBadInputNamingTheFrame) {
  auto terrain = TerrainReconstructor::Create(LocalFrame(GeoPoint{34.6, -117.38, 850}), {});
  ASSERT_TRUE(terrain);
  FramePose pose;
  pose.frame_name = "NAV_0007.jpg";
  pose.view.intrinsics = {64, 48, 60, 60, 31.5, 23.5};
  pose.height_agl_m = 100;
  Image image;
  image.width = 32;
  image.height = 48;
  image.channels = 1;
  image.pixels.assign(32 * 48, 128);
  auto r = terrain->AddFrame(image, pose);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("NAV_0007.jpg"), std::string::npos) << r.error().message;
  TerrainOptions bad;
  bad.min_parallax_deg = 0;
  auto v = bad.Validate();
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("min_parallax_deg"), std::string::npos);
}

// Two views of `inliers` points of a scene (normalised image coordinates, a little noise) and
// `outliers` pairs that agree on nothing.
struct ViewPair {
  std::vector<cv::Point2d> a, b;
};
ViewPair TwoViews(int inliers, int outliers, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1, 1);
  std::normal_distribution<double> noise(0, 0.2 / 400);
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.1, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(1, 0.2, 0.1);
  ViewPair v;
  for (int i = 0; i < inliers; ++i) {
    const Eigen::Vector3d x(4 * uniform(rng), 3 * uniform(rng), 10 + 3 * uniform(rng));
    const Eigen::Vector3d y = r * x + t;
    v.a.emplace_back(x.x() / x.z() + noise(rng), x.y() / x.z() + noise(rng));
    v.b.emplace_back(y.x() / y.z() + noise(rng), y.y() / y.z() + noise(rng));
  }
  for (int i = 0; i < outliers; ++i) {
    v.a.emplace_back(0.4 * uniform(rng), 0.3 * uniform(rng));
    v.b.emplace_back(0.4 * uniform(rng), 0.3 * uniform(rng));
  }
  return v;
}

int EssentialInliers(const ViewPair& v, int max_samples, cv::Mat* mask) {
  const cv::Mat e =
      cv::findEssentialMat(v.a, v.b, 1.0, cv::Point2d(0, 0), cv::RANSAC,
                           terrain_internal::kEpipolarConfidence, 1.0 / 400, max_samples, *mask);
  return e.empty() || mask->empty() ? 0 : cv::countNonZero(*mask);
}

// The pair's RANSAC draws only the samples that finding min_pair_inliers inliers needs: a pair
// with that many gets the very model of the unbounded search; one with fewer stays below it.
TEST(TerrainReconstruction, EpipolarSearchIsBoundedByWhatAPairNeedsToCount) {
  using terrain_internal::EpipolarSamplesToFind;
  constexpr int kMinInliers = TerrainOptions{}.min_pair_inliers;
  EXPECT_EQ(EpipolarSamplesToFind(kMinInliers, kMinInliers), 1);
  EXPECT_EQ(EpipolarSamplesToFind(kMinInliers, 2000), terrain_internal::kMaxEpipolarSamples);
  EXPECT_LT(EpipolarSamplesToFind(kMinInliers, 30), 100);
  for (unsigned seed = 1; seed <= 5; ++seed) {
    // 24 of 30 agree: the bound (49 samples) leaves RANSAC's own stop (17) alone.
    const ViewPair kept = TwoViews(24, 6, seed);
    cv::Mat unbounded, bounded;
    const int all = EssentialInliers(kept, terrain_internal::kMaxEpipolarSamples, &unbounded);
    const int some = EssentialInliers(kept, EpipolarSamplesToFind(kMinInliers, 30), &bounded);
    ASSERT_GE(all, kMinInliers) << "seed " << seed;
    EXPECT_EQ(some, all) << "seed " << seed;
    EXPECT_EQ(cv::countNonZero(unbounded != bounded), 0) << "seed " << seed;
    // 12 of 40 agree: the pair adds nothing with or without the bound.
    const ViewPair dropped = TwoViews(12, 28, seed);
    EXPECT_LT(EssentialInliers(dropped, EpipolarSamplesToFind(kMinInliers, 40), &bounded),
              kMinInliers);
    EXPECT_LT(EssentialInliers(dropped, terrain_internal::kMaxEpipolarSamples, &unbounded),
              kMinInliers);
  }
}

// Brighton Beach (DJI Phantom 3, gimbal, 40 m above take-off) over a park with tall trees. The
// reference is the altimeter's ground: camera altitude minus height above the take-off point,
// which is lawn and road level there.
TEST(TerrainReconstruction, BrightonBeachTreesStandAboveTheLawns) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  auto vehicle = ReplayVehicle::Open(testing::SharedDataPath("aerial/brighton_beach"));
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  VisualNavigatorOptions options;
  options.camera_stabilized = true;
  options.motion.tilt_prior_sigma_deg = 1.0;
  auto nav = VisualNavigator::Create(vehicle->frame(), options);
  ASSERT_TRUE(nav);
  auto terrain = TerrainReconstructor::Create(vehicle->frame(), {});
  ASSERT_TRUE(terrain);
  std::vector<FramePose> poses;
  for (std::size_t i = 0; i < vehicle->frame_count(); ++i) {
    vehicle->AdvanceTo(vehicle->FrameTime(i));
    auto image = vehicle->Capture(CameraId::kNavigation);
    ASSERT_TRUE(image) << image.error().message;
    auto report = nav->ProcessFrame(*image, vehicle->GetTelemetry());
    ASSERT_TRUE(report) << report.error().message;
    auto pose = FramePoseFromReport(*image, *report, options);
    ASSERT_TRUE(pose) << pose.error().message;
    const Registration& reg = report->registration;
    auto added = terrain->AddFrame(image->image, *pose,
                                   i > 0 && reg.accepted() ? &reg.homography_b_from_a : nullptr);
    ASSERT_TRUE(added) << added.error().message;
    poses.push_back(*pose);
  }
  // The smoothed trajectory, as the replay hands it over after the last frame.
  const auto trajectory = nav->Trajectory();
  ASSERT_EQ(trajectory.size(), poses.size());
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    ApplyTrajectoryPoint(trajectory[i], &poses[i]);
    EXPECT_TRUE(terrain->UpdatePose(i, poses[i]));
  }
  auto s = terrain->Finish();
  ASSERT_TRUE(s) << s.error().message;
  std::cout << TerrainSummaryJson(*s) << "\n";
  EXPECT_GT(s->points, 3000);
  EXPECT_LT(s->reprojection_rms_after_px, 1.0);
  // Lawns and roads at the altimeter's ground, the canopy 10-30 m above it.
  EXPECT_NEAR(s->height_above_altimeter_ground_p5_m, 0.0, 4.0);
  EXPECT_GT(s->height_above_altimeter_ground_p95_m, 8.0);
  EXPECT_LT(s->height_above_altimeter_ground_p95_m, 35.0);
}

}  // namespace
}  // namespace aeroasis
