#include "aeroasis/sim/camera.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "aeroasis/sim/terrain.hpp"
#include "common/pose_at.hpp"

namespace aeroasis {
namespace {

LocalFrame TestFrame() { return LocalFrame(GeoPoint{-10.0, 140.0, 0.0}); }

CameraModel TestCamera(int width, int height, double hfov_deg, int channels = 1,
                       double noise = 0.0) {
  return CameraModel::DownLooking(CameraSpec{width, height, hfov_deg, channels, noise});
}

using testing::PoseAt;

// A 1 m grid centred on the origin with one band of uniform albedo, flat at `elevation_m`.
Terrain UniformTerrain(int cells, float albedo, float elevation_m = 0.0F) {
  Terrain t(TestFrame(), -0.5 * cells, 0.5 * cells, 1.0, cells, cells, 1);
  for (int r = 0; r < cells; ++r) {
    for (int c = 0; c < cells; ++c) {
      t.elevation(c, r) = elevation_m;
      t.albedo(c, r, 0) = albedo;
    }
  }
  return t;
}

struct Stats {
  double mean = 0.0;
  double sd = 0.0;
};

Stats PixelStats(const Image& image) {
  double sum = 0.0, sum_sq = 0.0;
  for (const std::uint8_t p : image.pixels) {
    sum += p;
    sum_sq += static_cast<double>(p) * p;
  }
  const double n = static_cast<double>(image.pixels.size());
  const double mean = sum / n;
  return {mean, std::sqrt(std::max(0.0, sum_sq / n - mean * mean))};
}

// Centroid of the pixels brighter than halfway between the darkest and brightest ones.
Eigen::Vector2d BrightCentroid(const Image& image) {
  const auto [lo, hi] = std::minmax_element(image.pixels.begin(), image.pixels.end());
  const double threshold = 0.5 * (*lo + *hi);
  double sx = 0.0, sy = 0.0, sw = 0.0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const double w = image.at(x, y) - threshold;
      if (w <= 0.0) continue;
      sx += w * x;
      sy += w * y;
      sw += w;
    }
  }
  EXPECT_GT(sw, 0.0);
  return {sx / sw, sy / sw};
}

TEST(CameraModel, DownLookingIntrinsicsFollowTheFieldOfView) {
  const CameraModel camera = TestCamera(640, 480, 90.0, 3, 2.5);
  EXPECT_NEAR(camera.intrinsics.fx_px, 320.0, 1e-9);
  EXPECT_NEAR(camera.intrinsics.fy_px, 320.0, 1e-9);
  EXPECT_DOUBLE_EQ(camera.intrinsics.cx_px, 319.5);
  EXPECT_DOUBLE_EQ(camera.intrinsics.cy_px, 239.5);
  EXPECT_EQ(camera.channels, 3);
  EXPECT_DOUBLE_EQ(camera.noise_stddev, 2.5);
  EXPECT_NEAR(camera.rotation_body_from_camera.determinant(), 1.0, 1e-12);
}

TEST(CameraModel, DownLookingImageTopPointsForwardAndRightToTheRightWing) {
  const CameraModel camera = TestCamera(640, 480, 60.0);
  const double cx = camera.intrinsics.cx_px;
  const double cy = camera.intrinsics.cy_px;
  // Level, heading east, 100 m up: ahead (east) is image-up, the right wing (south) image-right.
  const Pose pose = PoseAt({0.0, 0.0, 100.0}, 90.0, 0.0, 0.0);
  const auto below = camera.Project(pose, {0.0, 0.0, 0.0});
  const auto ahead = camera.Project(pose, {20.0, 0.0, 0.0});
  const auto right = camera.Project(pose, {0.0, -20.0, 0.0});
  ASSERT_TRUE(below && ahead && right);
  EXPECT_NEAR(below->x(), cx, 1e-9);
  EXPECT_NEAR(below->y(), cy, 1e-9);
  EXPECT_LT(ahead->y(), cy - 50.0);
  EXPECT_NEAR(ahead->x(), cx, 1e-9);
  EXPECT_GT(right->x(), cx + 50.0);
  EXPECT_NEAR(right->y(), cy, 1e-9);
  // Nose up turns the belly forward: the camera looks ahead, so the point below moves image-down.
  const auto pitched = camera.Project(PoseAt({0.0, 0.0, 100.0}, 90.0, 10.0, 0.0), {0.0, 0.0, 0.0});
  ASSERT_TRUE(pitched);
  EXPECT_GT(pitched->y(), cy + 50.0);
  // Right wing down turns the belly to the left: the point below moves image-right.
  const auto rolled = camera.Project(PoseAt({0.0, 0.0, 100.0}, 90.0, 0.0, 10.0), {0.0, 0.0, 0.0});
  ASSERT_TRUE(rolled);
  EXPECT_GT(rolled->x(), cx + 50.0);
}

TEST(CameraModel, ProjectInvertsRay) {
  const CameraModel camera = TestCamera(320, 240, 70.0);
  for (const Pose& pose :
       {PoseAt({10.0, -20.0, 300.0}, 0.0, 0.0, 0.0), PoseAt({-5.0, 7.0, 1500.0}, 123.0, 8.0, -5.0),
        PoseAt({0.0, 0.0, 50.0}, 271.0, -12.0, 9.0)}) {
    for (const Eigen::Vector2d& pixel :
         {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(319.0, 239.0), Eigen::Vector2d(100.3, 17.8),
          Eigen::Vector2d(159.5, 119.5)}) {
      const Eigen::Vector3d ray = camera.RayEnu(pose, pixel);
      EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
      const auto back = camera.Project(pose, pose.position_enu_m + 250.0 * ray);
      ASSERT_TRUE(back.has_value());
      EXPECT_NEAR((*back - pixel).norm(), 0.0, 1e-9);
    }
  }
}

TEST(CameraModel, ProjectRejectsPointsBehindTheCameraOrOffTheImage) {
  const CameraModel camera = TestCamera(320, 240, 60.0);
  const Pose pose = PoseAt({0.0, 0.0, 100.0}, 0.0, 0.0, 0.0);
  EXPECT_FALSE(
      camera.Project(pose, {0.0, 0.0, 200.0}).has_value());  // above: behind a nadir camera
  EXPECT_FALSE(camera.Project(pose, {500.0, 0.0, 0.0}).has_value());  // far outside the field
}

TEST(RenderView, FlatGroundRendersAtItsAlbedo) {
  const Terrain t = UniformTerrain(400, 0.5F, 30.0F);
  const Image image =
      RenderView(t, TestCamera(80, 60, 60.0), PoseAt({0.0, 0.0, 150.0}, 40.0, 3.0, -2.0), nullptr);
  ASSERT_EQ(image.width, 80);
  ASSERT_EQ(image.height, 60);
  ASSERT_EQ(image.channels, 1);
  for (const std::uint8_t p : image.pixels) ASSERT_NEAR(p, 127.5, 1.0);
}

TEST(RenderView, LandmarkLandsWhereCameraModelProjectsIt) {
  // A gently tilted plane (bilinear interpolation reproduces it exactly) with dark albedo and one
  // bright 7 m square landmark centred on a cell centre.
  const int cells = 300;
  Terrain t(TestFrame(), -150.0, 150.0, 1.0, cells, cells, 3);
  auto ground_z = [](double e, double n) { return 20.0 + 0.05 * e + 0.02 * n; };
  const Eigen::Vector2d landmark_en(32.5, -17.5);
  for (int r = 0; r < cells; ++r) {
    for (int c = 0; c < cells; ++c) {
      const Eigen::Vector2d centre = t.CellCentre(c, r);
      t.elevation(c, r) = static_cast<float>(ground_z(centre.x(), centre.y()));
      const bool on_landmark = (centre - landmark_en).cwiseAbs().maxCoeff() < 3.6;
      for (int b = 0; b < 3; ++b) t.albedo(c, r, b) = on_landmark ? 0.9F : 0.1F;
    }
  }
  const Eigen::Vector3d landmark_enu(landmark_en.x(), landmark_en.y(),
                                     ground_z(landmark_en.x(), landmark_en.y()));
  const CameraModel camera = TestCamera(320, 240, 50.0);

  // Low (pixels smaller than cells) and higher up, where pixels span 1 to 4 cells and the
  // pyramid's box filter and coarse surface come into play.
  for (const double altitude_m : {170.0, 420.0, 700.0, 1400.0}) {
    const Pose pose = PoseAt({5.0, -3.0, altitude_m}, 30.0, 6.0, -4.0);
    const auto expected = camera.Project(pose, landmark_enu);
    ASSERT_TRUE(expected.has_value());
    ASSERT_GT(expected->x(), 20.0);
    ASSERT_LT(expected->x(), 300.0);
    ASSERT_GT(expected->y(), 20.0);
    ASSERT_LT(expected->y(), 220.0);
    const Image image = RenderView(t, camera, pose, nullptr);
    const Eigen::Vector2d centroid = BrightCentroid(image);
    EXPECT_LT((centroid - *expected).norm(), 1.5)
        << "altitude " << altitude_m << ": rendered at (" << centroid.transpose()
        << "), projected at (" << expected->transpose() << ")";
  }
}

TEST(RenderView, DoesNotAliasTextureFinerThanAPixel) {
  // A one-cell checkerboard seen with pixels several cells across: point sampling would give a
  // random salt-and-pepper image; box filtering gives uniform mid-grey.
  const int cells = 1000;
  Terrain t = UniformTerrain(cells, 0.0F);
  for (int r = 0; r < cells; ++r) {
    for (int c = 0; c < cells; ++c) t.albedo(c, r, 0) = (r + c) % 2 == 0 ? 0.1F : 0.9F;
  }
  const Image image = RenderView(t, TestCamera(160, 120, 50.0),
                                 PoseAt({3.0, -7.0, 600.0}, 17.0, 2.0, 1.0), nullptr);
  const Stats stats = PixelStats(image);
  EXPECT_NEAR(stats.mean, 127.5, 3.0);
  EXPECT_LT(stats.sd, 4.0);
}

TEST(RenderView, SlopesFacingTheSunAreBrighter) {
  // The sun is in the north-west: a slope facing west (rising eastward) is lit more than one
  // facing east.
  auto render_centre = [](double rise_per_m_east) {
    Terrain t = UniformTerrain(300, 0.4F);
    for (int r = 0; r < 300; ++r) {
      for (int c = 0; c < 300; ++c) {
        t.elevation(c, r) = static_cast<float>(rise_per_m_east * t.CellCentre(c, r).x());
      }
    }
    const Image image =
        RenderView(t, TestCamera(40, 30, 40.0), PoseAt({0.0, 0.0, 200.0}, 0.0, 0.0, 0.0), nullptr);
    return PixelStats(image).mean;
  };
  const double facing_west = render_centre(0.4);
  const double flat = render_centre(0.0);
  const double facing_east = render_centre(-0.4);
  EXPECT_GT(facing_west, flat + 10.0);
  EXPECT_LT(facing_east, flat - 10.0);
}

TEST(RenderView, RaysThatMissTheMapAreBlack) {
  const Terrain t = UniformTerrain(100, 0.6F);  // 100 m across
  const CameraModel camera = TestCamera(64, 48, 120.0);
  const Image image = RenderView(t, camera, PoseAt({0.0, 0.0, 60.0}, 0.0, 0.0, 0.0), nullptr);
  EXPECT_EQ(image.at(0, 0), 0);      // the corners look ~170 m out
  EXPECT_GT(image.at(32, 24), 100);  // the centre sees the map
  // Pitched far nose-up, the upper part of the image is sky.
  const Image sky =
      RenderView(t, TestCamera(64, 48, 60.0), PoseAt({0.0, 0.0, 60.0}, 0.0, 75.0, 0.0), nullptr);
  EXPECT_EQ(sky.at(32, 0), 0);
}

TEST(RenderView, NoiseIsReproducibleForASeedAndHasTheRequestedSpread) {
  const Terrain t = UniformTerrain(400, 0.5F);
  const CameraModel camera = TestCamera(160, 120, 60.0, 1, 4.0);
  const Pose pose = PoseAt({0.0, 0.0, 100.0}, 0.0, 0.0, 0.0);
  Rng a(11), b(11), c(12);
  const Image first = RenderView(t, camera, pose, &a);
  const Image again = RenderView(t, camera, pose, &b);
  const Image other = RenderView(t, camera, pose, &c);
  EXPECT_EQ(first.pixels, again.pixels);
  EXPECT_NE(first.pixels, other.pixels);
  const Stats stats = PixelStats(first);
  EXPECT_NEAR(stats.mean, 127.5, 0.3);
  EXPECT_NEAR(stats.sd, 4.0, 0.3);
}

TEST(RenderView, ColourCamerasGiveBgrAndGreyCamerasOpenCvLuminance) {
  Terrain t(TestFrame(), -100.0, 100.0, 1.0, 200, 200, 3);
  for (int r = 0; r < 200; ++r) {
    for (int c = 0; c < 200; ++c) {
      t.albedo(c, r, 0) = 0.2F;  // B
      t.albedo(c, r, 1) = 0.4F;  // G
      t.albedo(c, r, 2) = 0.8F;  // R
    }
  }
  const Pose pose = PoseAt({0.0, 0.0, 50.0}, 0.0, 0.0, 0.0);
  const Image colour = RenderView(t, TestCamera(20, 10, 40.0, 3), pose, nullptr);
  ASSERT_EQ(colour.channels, 3);
  EXPECT_NEAR(colour.at(10, 5, 0), 51, 1);
  EXPECT_NEAR(colour.at(10, 5, 1), 102, 1);
  EXPECT_NEAR(colour.at(10, 5, 2), 204, 1);
  const Image grey = RenderView(t, TestCamera(20, 10, 40.0, 1), pose, nullptr);
  ASSERT_EQ(grey.channels, 1);
  EXPECT_NEAR(grey.at(10, 5), 255.0 * (0.114 * 0.2 + 0.587 * 0.4 + 0.299 * 0.8), 1.0);
}

// Rolling ground with cells of 2 m (relief and albedo varying over a few cells), 1 km across.
Terrain RollingTerrain() {
  const int cells = 500;
  Terrain t(TestFrame(), -500.0, 500.0, 2.0, cells, cells, 3);
  for (int r = 0; r < cells; ++r) {
    for (int c = 0; c < cells; ++c) {
      const Eigen::Vector2d p = t.CellCentre(c, r);
      t.elevation(c, r) =
          static_cast<float>(4.0 * std::sin(p.x() / 9.0) * std::cos(p.y() / 13.0) + 0.02 * p.x());
      for (int b = 0; b < 3; ++b) {
        t.albedo(c, r, b) =
            static_cast<float>(0.4 + 0.25 * std::sin(p.x() / (3.0 + b)) * std::sin(p.y() / 5.0));
      }
    }
  }
  return t;
}

TEST(RenderView, PixelsFinerThanACellAreShadedByTheSlopeOneCellEitherSide) {
  // What a pixel finer than a cell must show, computed from Terrain's own samplers: the ray's hit,
  // the albedo there and the Lambert shading of the surface's slope by differences one cell either
  // side, under the renderer's sun (north-west, 40 degrees up) with its ambient share of 0.35.
  const Terrain t = RollingTerrain();
  const CameraModel camera = TestCamera(96, 72, 50.0, 3);  // about 1.2 m per pixel at 120 m
  const Pose pose = PoseAt({20.0, -30.0, 120.0}, 30.0, 4.0, -3.0);
  const Image image = RenderView(t, camera, pose, nullptr);
  const double az = DegToRad(315.0), el = DegToRad(40.0);
  const Eigen::Vector3d sun(std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), std::sin(el));
  const double ambient = 0.35, h = t.resolution_m();
  int compared = 0, within_one = 0, worst = 0;
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      const auto hit = t.IntersectRay(pose.position_enu_m, camera.RayEnu(pose, {u, v}));
      ASSERT_TRUE(hit);
      const double gx =
          (t.ElevationAt(hit->x() + h, hit->y()) - t.ElevationAt(hit->x() - h, hit->y())) / (2 * h);
      const double gy =
          (t.ElevationAt(hit->x(), hit->y() + h) - t.ElevationAt(hit->x(), hit->y() - h)) / (2 * h);
      const double lambert = std::max(
          0.0, (-gx * sun.x() - gy * sun.y() + sun.z()) / std::sqrt(gx * gx + gy * gy + 1));
      const double shade =
          255.0 * (ambient + (1 - ambient) * lambert) / (ambient + (1 - ambient) * sun.z());
      for (int b = 0; b < 3; ++b) {
        const double expected = std::clamp(shade * t.AlbedoAt(hit->x(), hit->y(), b), 0.0, 255.0);
        const int error = static_cast<int>(std::lround(std::abs(image.at(u, v, b) - expected)));
        ++compared;
        within_one += error <= 1 ? 1 : 0;
        worst = std::max(worst, error);
      }
    }
  }
  // Rounding to grey levels gives up to half a level; the ray casts' tolerance (millimetres)
  // moves the odd pixel by one more.
  EXPECT_GE(within_one, 0.999 * compared);
  EXPECT_LE(worst, 2);
}

TEST(TerrainRenderer, AFrameDoesNotDependOnTheFramesRenderedBeforeIt) {
  // The surface it keeps is filled as frames first see it: a frame rendered after others, over
  // ground already seen and not, is the frame a fresh renderer gives.
  const Terrain t = RollingTerrain();
  const CameraModel nav = TestCamera(64, 48, 50.0, 1, 2.0);
  const CameraModel science = TestCamera(96, 72, 75.0, 3, 2.0);
  const Pose here = PoseAt({0.0, 0.0, 150.0}, 10.0, 2.0, 1.0);
  const Pose there = PoseAt({300.0, 250.0, 180.0}, 200.0, -3.0, 2.0);
  TerrainRenderer renderer(t);
  Rng earlier(5);
  (void)renderer.Render(science, there, &earlier);
  (void)renderer.Render(nav, here, &earlier);
  Rng a(9), b(9);
  const Image after_others = renderer.Render(science, here, &a);
  const Image fresh = RenderView(t, science, here, &b);
  EXPECT_EQ(after_others.pixels, fresh.pixels);
}

}  // namespace
}  // namespace aeroasis
