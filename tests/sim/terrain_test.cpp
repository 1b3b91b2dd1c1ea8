#include "aeroasis/sim/terrain.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

LocalFrame TestFrame() { return LocalFrame(GeoPoint{-10.0, 140.0, 0.0}); }

// 2 km at 4 m: the smallest map on which every unit is promised, and fast to generate.
TerrainSpec TwoKilometreSpec(const std::string& style, std::uint64_t seed) {
  TerrainSpec spec;
  spec.style = style;
  spec.seed = seed;
  spec.extent_m = 2000.0;
  spec.resolution_m = 4.0;
  spec.base_elevation_m = 100.0;
  spec.relief_m = 30.0;
  return spec;
}

Terrain Generate(const TerrainSpec& spec) {
  auto terrain = MakeTerrain(spec, TestFrame(), "test.yaml");
  EXPECT_TRUE(terrain.has_value()) << (terrain ? "" : terrain.error().message);
  return std::move(*terrain);
}

double Grey(const Terrain& t, int col, int row) {
  return (t.albedo(col, row, 0) + t.albedo(col, row, 1) + t.albedo(col, row, 2)) / 3.0;
}

// A 1 m grid of cols x rows cells centred on the origin, flat at `elevation_m`.
Terrain FlatTerrain(int cols, int rows, float elevation_m, int bands = 1) {
  Terrain t(TestFrame(), -0.5 * cols, 0.5 * rows, 1.0, cols, rows, bands);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) t.elevation(c, r) = elevation_m;
  }
  return t;
}

TEST(TerrainUnit, NamesAreSnakeCase) {
  EXPECT_EQ(TerrainUnitName(TerrainUnit::kPlains), "plains");
  EXPECT_EQ(TerrainUnitName(TerrainUnit::kLake), "lake");
  EXPECT_EQ(TerrainUnitName(TerrainUnit::kDunes), "dunes");
  EXPECT_EQ(TerrainUnitName(TerrainUnit::kChannel), "channel");
  EXPECT_EQ(TerrainUnitName(TerrainUnit::kCryovolcanicFlow), "cryovolcanic_flow");
  EXPECT_EQ(TerrainUnitName(TerrainUnit::kCrater), "crater");
}

TEST(Terrain, CellCentresFollowTheGridConvention) {
  const Terrain t(TestFrame(), -10.0, 20.0, 2.0, 5, 4, 1);
  EXPECT_DOUBLE_EQ(t.east_m(), 0.0);
  EXPECT_DOUBLE_EQ(t.south_m(), 12.0);
  EXPECT_TRUE(t.CellCentre(0, 0).isApprox(Eigen::Vector2d(-9.0, 19.0)));
  EXPECT_TRUE(t.CellCentre(4, 3).isApprox(Eigen::Vector2d(-1.0, 13.0)));
  EXPECT_TRUE(t.Contains(-10.0, 12.0));
  EXPECT_TRUE(t.Contains(-5.0, 15.0));
  EXPECT_FALSE(t.Contains(0.5, 15.0));
  EXPECT_FALSE(t.Contains(-5.0, 20.5));
}

TEST(Terrain, SamplesBilinearlyBetweenCellCentresAndClampsAtTheBorder) {
  Terrain t(TestFrame(), 0.0, 2.0, 1.0, 2, 2, 1);
  t.elevation(0, 0) = 0.0F;  // NW
  t.elevation(1, 0) = 10.0F;
  t.elevation(0, 1) = 20.0F;
  t.elevation(1, 1) = 30.0F;
  t.albedo(1, 1, 0) = 0.8F;
  EXPECT_DOUBLE_EQ(t.ElevationAt(0.5, 1.5), 0.0);
  EXPECT_DOUBLE_EQ(t.ElevationAt(1.0, 1.5), 5.0);
  EXPECT_DOUBLE_EQ(t.ElevationAt(1.0, 1.0), 15.0);
  EXPECT_DOUBLE_EQ(t.ElevationAt(-50.0, 50.0), 0.0);   // clamped to the NW cell
  EXPECT_DOUBLE_EQ(t.ElevationAt(50.0, -50.0), 30.0);  // and to the SE one
  EXPECT_NEAR(t.AlbedoAt(1.0, 1.0, 0), 0.2, 1e-6);
  EXPECT_NEAR(t.AlbedoAt(1.5, 0.5, 0), 0.8, 1e-6);
}

TEST(Terrain, UnitAtTakesTheNearestCell) {
  Terrain t(TestFrame(), 0.0, 2.0, 1.0, 2, 2, 1);
  t.unit(1, 1) = TerrainUnit::kCrater;
  EXPECT_EQ(t.UnitAt(1.2, 0.9), TerrainUnit::kCrater);
  EXPECT_EQ(t.UnitAt(0.9, 0.9), TerrainUnit::kPlains);
  EXPECT_EQ(t.UnitAt(9.0, -9.0), TerrainUnit::kCrater);
}

TEST(Terrain, ElevationBoundsFollowWrites) {
  Terrain t = FlatTerrain(4, 4, 5.0F);
  EXPECT_DOUBLE_EQ(t.MinElevationM(), 5.0);
  EXPECT_DOUBLE_EQ(t.MaxElevationM(), 5.0);
  t.elevation(2, 1) = 40.0F;
  t.elevation(3, 3) = -2.0F;
  EXPECT_DOUBLE_EQ(t.MinElevationM(), -2.0);
  EXPECT_DOUBLE_EQ(t.MaxElevationM(), 40.0);
}

TEST(Terrain, RayHitsAFlatMapStraightBelow) {
  const Terrain t = FlatTerrain(50, 50, 12.0F);
  const auto hit = t.IntersectRay({3.0, 4.0, 100.0}, {0.0, 0.0, -1.0});
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR((*hit - Eigen::Vector3d(3.0, 4.0, 12.0)).norm(), 0.0, 1e-6);
}

TEST(Terrain, RayHitsSurfaceAtElevation) {
  const Terrain t = Generate(TwoKilometreSpec("titan", 4));
  const Eigen::Vector3d origin(-150.0, 220.0, 6000.0);
  for (const Eigen::Vector3d& direction :
       {Eigen::Vector3d(0.0, 0.0, -1.0), Eigen::Vector3d(0.05, -0.08, -1.0),
        Eigen::Vector3d(-0.1, 0.12, -1.0)}) {
    const auto hit = t.IntersectRay(origin, direction);
    ASSERT_TRUE(hit.has_value());
    EXPECT_NEAR(hit->z(), t.ElevationAt(hit->x(), hit->y()), 1e-3);
    // On the ray, and the first crossing: every point above the hit is above the ground.
    const Eigen::Vector3d d = direction.normalized();
    const double range = (*hit - origin).dot(d);
    EXPECT_NEAR((*hit - (origin + range * d)).norm(), 0.0, 1e-6);
    for (double s = range - 200.0; s < range - 0.01; s += 0.5) {
      const Eigen::Vector3d p = origin + s * d;
      ASSERT_GT(p.z(), t.ElevationAt(p.x(), p.y())) << "ray passes below ground before the hit";
    }
  }
}

TEST(Terrain, RayMissesWhenPointingUpOrLeavingTheMap) {
  const Terrain t = FlatTerrain(100, 100, 0.0F);
  EXPECT_FALSE(t.IntersectRay({0.0, 0.0, 10.0}, {0.0, 0.0, 1.0}).has_value());
  EXPECT_FALSE(t.IntersectRay({0.0, 0.0, 10.0}, {1.0, 0.0, 0.0}).has_value());
  // Leaves the 100 m map (edges at +-50 m) long before descending 100 m.
  EXPECT_FALSE(t.IntersectRay({0.0, 0.0, 100.0}, {1.0, 0.0, -0.1}).has_value());
  // Starts off the map and comes down on it.
  const auto hit = t.IntersectRay({-80.0, 0.0, 50.0}, {1.0, 0.0, -1.0});
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->x(), -30.0, 1e-6);
}

TEST(TerrainGenerator, IsDeterministicForASeed) {
  const Terrain a = Generate(TwoKilometreSpec("titan", 7));
  const Terrain b = Generate(TwoKilometreSpec("titan", 7));
  const Terrain c = Generate(TwoKilometreSpec("titan", 8));
  ASSERT_EQ(a.cols(), b.cols());
  ASSERT_EQ(a.cols(), c.cols());
  int differing = 0;
  for (int r = 0; r < a.rows(); ++r) {
    for (int col = 0; col < a.cols(); ++col) {
      ASSERT_EQ(a.elevation(col, r), b.elevation(col, r));
      ASSERT_EQ(a.unit(col, r), b.unit(col, r));
      for (int band = 0; band < 3; ++band)
        ASSERT_EQ(a.albedo(col, r, band), b.albedo(col, r, band));
      if (a.elevation(col, r) != c.elevation(col, r)) ++differing;
    }
  }
  EXPECT_GT(differing, a.cols() * a.rows() / 2) << "another seed should give another world";
}

TEST(TerrainGenerator, MapIsCentredOnTheOriginAtTheRequestedResolution) {
  const Terrain t = Generate(TwoKilometreSpec("mojave", 1));
  EXPECT_EQ(t.cols(), 500);
  EXPECT_EQ(t.rows(), 500);
  EXPECT_EQ(t.bands(), 3);
  EXPECT_DOUBLE_EQ(t.resolution_m(), 4.0);
  EXPECT_DOUBLE_EQ(t.west_m(), -1000.0);
  EXPECT_DOUBLE_EQ(t.north_m(), 1000.0);
}

TEST(TerrainGenerator, ContainsEveryUnitOnATwoKilometreMap) {
  for (const char* style : {"titan", "mojave"}) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const Terrain t = Generate(TwoKilometreSpec(style, seed));
      std::array<int, kTerrainUnitCount> cells{};
      for (int r = 0; r < t.rows(); ++r) {
        for (int c = 0; c < t.cols(); ++c) ++cells[static_cast<int>(t.unit(c, r))];
      }
      for (int u = 0; u < kTerrainUnitCount; ++u) {
        // At least a few hundred square metres of each: enough for a classifier to find.
        EXPECT_GE(cells[u], 20) << style << " seed " << seed << ": too little "
                                << TerrainUnitName(static_cast<TerrainUnit>(u));
      }
      EXPECT_GT(cells[0], t.cols() * t.rows() / 2) << "plains are the background";
    }
  }
}

TEST(TerrainGenerator, UnitsDifferInAlbedoOrTexture) {
  for (const char* style : {"titan", "mojave"}) {
    const Terrain t = Generate(TwoKilometreSpec(style, 3));
    std::array<double, kTerrainUnitCount> sum{}, sum_sq{};
    std::array<int, kTerrainUnitCount> n{};
    for (int r = 0; r < t.rows(); ++r) {
      for (int c = 0; c < t.cols(); ++c) {
        const int u = static_cast<int>(t.unit(c, r));
        const double g = Grey(t, c, r);
        sum[u] += g;
        sum_sq[u] += g * g;
        ++n[u];
      }
    }
    std::array<double, kTerrainUnitCount> mean{}, spread{};
    for (int u = 0; u < kTerrainUnitCount; ++u) {
      ASSERT_GT(n[u], 0);
      mean[u] = sum[u] / n[u];
      spread[u] = std::sqrt(std::max(0.0, sum_sq[u] / n[u] - mean[u] * mean[u]));
    }
    for (int a = 0; a < kTerrainUnitCount; ++a) {
      for (int b = a + 1; b < kTerrainUnitCount; ++b) {
        const bool albedo_differs = std::abs(mean[a] - mean[b]) > 0.03;
        const bool texture_differs =
            std::max(spread[a], spread[b]) > 1.5 * std::min(spread[a], spread[b]);
        EXPECT_TRUE(albedo_differs || texture_differs)
            << style << ": " << TerrainUnitName(static_cast<TerrainUnit>(a)) << " (mean " << mean[a]
            << ", sd " << spread[a] << ") looks like "
            << TerrainUnitName(static_cast<TerrainUnit>(b)) << " (mean " << mean[b] << ", sd "
            << spread[b] << ")";
      }
    }
    if (std::string(style) == "titan") {
      for (int u = 0; u < kTerrainUnitCount; ++u) {
        if (u != static_cast<int>(TerrainUnit::kLake)) {
          EXPECT_LT(mean[1], 0.5 * mean[u]);
        }
      }
    } else {
      for (int u = 0; u < kTerrainUnitCount; ++u) {
        if (u != static_cast<int>(TerrainUnit::kLake)) {
          EXPECT_GT(mean[1], mean[u]);
        }
      }
    }
  }
}

TEST(TerrainGenerator, LakeSurfaceIsFlatAndChannelsAreCarvedBelowTheirBanks) {
  const Terrain t = Generate(TwoKilometreSpec("titan", 2));
  float lake_lo = 1e9F, lake_hi = -1e9F;
  int channel_cells = 0, below_banks = 0;
  for (int r = 3; r < t.rows() - 3; ++r) {
    for (int c = 3; c < t.cols() - 3; ++c) {
      if (t.unit(c, r) == TerrainUnit::kLake) {
        lake_lo = std::min(lake_lo, t.elevation(c, r));
        lake_hi = std::max(lake_hi, t.elevation(c, r));
      }
      if (t.unit(c, r) != TerrainUnit::kChannel) continue;
      double plains_sum = 0.0;
      int plains = 0;
      for (int dr = -3; dr <= 3; ++dr) {
        for (int dc = -3; dc <= 3; ++dc) {
          if (t.unit(c + dc, r + dr) != TerrainUnit::kPlains) continue;
          plains_sum += t.elevation(c + dc, r + dr);
          ++plains;
        }
      }
      if (plains == 0) continue;
      ++channel_cells;
      if (t.elevation(c, r) < plains_sum / plains) ++below_banks;
    }
  }
  // A 2 km map holds one lake, so all of its cells share one level.
  EXPECT_LT(lake_hi - lake_lo, 1e-3);
  ASSERT_GT(channel_cells, 20);
  EXPECT_GT(below_banks, 0.9 * channel_cells);
}

TEST(TerrainGenerator, ReliefSpansRoughlyTheRequestedRange) {
  TerrainSpec spec = TwoKilometreSpec("mojave", 5);
  spec.relief_m = 40.0;
  const Terrain t = Generate(spec);
  std::vector<float> z;
  for (int r = 0; r < t.rows(); ++r) {
    for (int c = 0; c < t.cols(); ++c) {
      if (t.unit(c, r) == TerrainUnit::kPlains) z.push_back(t.elevation(c, r));
    }
  }
  std::sort(z.begin(), z.end());
  const double span = z[z.size() * 98 / 100] - z[z.size() * 2 / 100];
  EXPECT_GT(span, 0.4 * spec.relief_m);
  EXPECT_LT(span, 2.0 * spec.relief_m);
  EXPECT_NEAR(z[z.size() / 2], spec.base_elevation_m, spec.relief_m);
}

TEST(TerrainGenerator, RejectsAnUnknownStyleOrAnUnusableGrid) {
  TerrainSpec spec = TwoKilometreSpec("venus", 1);
  auto bad_style = MakeTerrain(spec, TestFrame(), "mission.yaml");
  ASSERT_FALSE(bad_style.has_value());
  EXPECT_NE(bad_style.error().message.find("mission.yaml"), std::string::npos);
  EXPECT_NE(bad_style.error().message.find("terrain.style"), std::string::npos);

  spec = TwoKilometreSpec("titan", 1);
  spec.resolution_m = 0.0;
  auto bad_resolution = MakeTerrain(spec, TestFrame(), "mission.yaml");
  ASSERT_FALSE(bad_resolution.has_value());
  EXPECT_NE(bad_resolution.error().message.find("terrain.resolution_m"), std::string::npos);

  spec.resolution_m = 0.01;  // 200 000 cells a side
  EXPECT_FALSE(MakeTerrain(spec, TestFrame(), "mission.yaml").has_value());
}

TEST(TerrainGenerator, SmallMapsStillGenerate) {
  for (const double extent_m : {4.0, 100.0, 600.0}) {
    TerrainSpec spec = TwoKilometreSpec("titan", 9);
    spec.extent_m = extent_m;
    spec.resolution_m = 2.0;
    const Terrain t = Generate(spec);
    EXPECT_EQ(t.cols(), static_cast<int>(extent_m / 2.0));
  }
}

class OrthophotoTerrain : public ::testing::Test {
 protected:
  TerrainSpec Spec(const std::filesystem::path& path) const {
    TerrainSpec spec;
    spec.source = TerrainSpec::Source::kOrthophoto;
    spec.orthophoto_path = path.string();
    spec.orthophoto_resolution_m = 0.5;
    spec.base_elevation_m = 7.0;
    return spec;
  }

  testing::UniqueTempDir temp_{"terrain_test"};
  std::filesystem::path dir_ = temp_.path();
};

TEST_F(OrthophotoTerrain, LoadsAnImageNorthUpAndCentredOnTheOrigin) {
  cv::Mat image(3, 4, CV_8UC3);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) image.at<cv::Vec3b>(r, c) = cv::Vec3b(10 * c, 50 * r, 200);
  }
  const auto path = dir_ / "ortho.png";
  ASSERT_TRUE(cv::imwrite(path.string(), image));

  const auto terrain = MakeTerrain(Spec(path), TestFrame(), "mission.yaml");
  ASSERT_TRUE(terrain.has_value()) << terrain.error().message;
  const Terrain& t = *terrain;
  EXPECT_EQ(t.cols(), 4);
  EXPECT_EQ(t.rows(), 3);
  EXPECT_EQ(t.bands(), 3);
  EXPECT_DOUBLE_EQ(t.west_m(), -1.0);
  EXPECT_DOUBLE_EQ(t.north_m(), 0.75);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      EXPECT_FLOAT_EQ(t.elevation(c, r), 7.0F);
      EXPECT_EQ(t.unit(c, r), TerrainUnit::kPlains);
      const cv::Vec3b px = image.at<cv::Vec3b>(r, c);
      for (int b = 0; b < 3; ++b) EXPECT_NEAR(t.albedo(c, r, b), px[b] / 255.0, 1e-6);
    }
  }
  // Pixel (0,0) is the north-west corner.
  const Eigen::Vector2d nw = t.CellCentre(0, 0);
  EXPECT_LT(nw.x(), 0.0);
  EXPECT_GT(nw.y(), 0.0);
  EXPECT_NEAR(t.AlbedoAt(nw.x(), nw.y(), 2), 200.0 / 255.0, 1e-6);
}

TEST_F(OrthophotoTerrain, MissingOrCorruptFileGivesAnErrorNamingTheField) {
  const auto missing = dir_ / "nowhere.png";
  auto result = MakeTerrain(Spec(missing), TestFrame(), "mission.yaml");
  ASSERT_FALSE(result.has_value());
  const std::string& message = result.error().message;
  EXPECT_NE(message.find("mission.yaml: terrain.orthophoto_path: cannot read image '" +
                         missing.string() + "'"),
            std::string::npos)
      << message;

  const auto corrupt = dir_ / "corrupt.png";
  std::ofstream(corrupt) << "this is not a PNG";
  result = MakeTerrain(Spec(corrupt), TestFrame(), "mission.yaml");
  ASSERT_FALSE(result.has_value());
  EXPECT_NE(result.error().message.find("cannot read image"), std::string::npos);
}

}  // namespace
}  // namespace aeroasis
