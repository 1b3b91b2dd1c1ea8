// The camera renderer's lane kernels (sim/src/render_lanes.hpp): every kernel this CPU runs renders
// the scalar renderer's frames bit for bit -- grey and colour cameras over one- and three-band
// terrain, frame sizes that do not fill the kernels' blocks of rows, steep relief where searches
// fall back to the exact march, rays above the horizon and off the map, and pixel noise -- and
// draws the scalar noise deviates and quantises levels as the scalar code does.
#include "render_lanes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "aeroasis/sim/camera.hpp"
#include "aeroasis/sim/terrain.hpp"
#include "common/pose_at.hpp"

namespace aeroasis::render_internal {
namespace {

std::string KernelName(RenderKernel kernel) {
  switch (kernel) {
    case RenderKernel::kScalar:
      return "scalar";
    case RenderKernel::kAvx2:
      return "avx2";
    case RenderKernel::kAvx512:
      return "avx512";
  }
  return "unknown";
}

// Rolling relief with ridges steep enough (slopes to about 1.5) that grazing rays fail the secant
// search, on a 2 m grid.
Terrain RidgedTerrain(int bands) {
  const int cells = 400;
  Terrain t(LocalFrame(GeoPoint{-10.0, 140.0, 0.0}), -400.0, 400.0, 2.0, cells, cells, bands);
  for (int r = 0; r < cells; ++r) {
    for (int c = 0; c < cells; ++c) {
      const Eigen::Vector2d p = t.CellCentre(c, r);
      const double ridge =
          12.0 * std::max(0.0, std::sin(p.x() / 25.0 + 0.3 * std::cos(p.y() / 40.0)));
      // And a cliff 20 m high facing west at 100 m east.
      const double cliff = 20.0 * std::clamp((p.x() - 100.0) / 6.0, 0.0, 1.0);
      t.elevation(c, r) = static_cast<float>(
          ridge * ridge / 12.0 + 4.0 * std::sin(p.x() / 9.0) * std::cos(p.y() / 13.0) + cliff);
      for (int b = 0; b < bands; ++b) {
        t.albedo(c, r, b) =
            static_cast<float>(0.4 + 0.25 * std::sin(p.x() / (3.0 + b)) * std::sin(p.y() / 5.0));
      }
    }
  }
  return t;
}

using testing::PoseAt;

TEST(RenderLanes, TheScalarKernelIsAlwaysAvailableAndLast) {
  const std::vector<RenderKernel> kernels = AvailableRenderKernels();
  ASSERT_FALSE(kernels.empty());
  EXPECT_EQ(kernels.back(), RenderKernel::kScalar);
}

TEST(RenderLanes, EveryKernelRendersTheScalarFrames) {
  const std::vector<Pose> poses = {
      PoseAt({0.0, 0.0, 60.0}, 10.0, 2.0, 1.0),       // nearly nadir
      PoseAt({-120.0, 60.0, 40.0}, 75.0, 8.0, -4.0),  // low over the ridges
      PoseAt({30.0, -20.0, 25.0}, 200.0, 35.0, 3.0),  // tilted, low: grazing rays on the ridges
      PoseAt({30.0, -20.0, 60.0}, 200.0, 62.0, 3.0),  // tilted past the horizon
      PoseAt({70.0, 0.0, 35.0}, 90.0, 30.0, 0.0),     // facing the cliff
      PoseAt({70.0, 0.0, 35.0}, 90.0, -30.0, 0.0),
      PoseAt({70.0, 0.0, 35.0}, 90.0, 0.0, 30.0),
      PoseAt({70.0, 0.0, 35.0}, 90.0, 0.0, -30.0),
      PoseAt({370.0, 350.0, 90.0}, 45.0, 5.0, 0.0),   // at the map's corner: rays off the map
      PoseAt({392.0, -100.0, 30.0}, 0.0, 0.0, 0.0),   // over the east edge: its last cells
      PoseAt({-100.0, -392.0, 30.0}, 0.0, 0.0, 0.0),  // over the south edge
      PoseAt({0.0, 0.0, 3000.0}, 0.0, 0.0, 0.0),      // pixels wider than a cell (the pyramid)
  };
  for (const int bands : {1, 3}) {
    const Terrain terrain = RidgedTerrain(bands);
    for (const CameraSpec& spec :
         {CameraSpec{67, 45, 50.0, 1, 2.0}, CameraSpec{96, 72, 75.0, 3, 2.0},
          CameraSpec{40, 33, 40.0, 3, 0.0}}) {
      const CameraModel camera = CameraModel::DownLooking(spec);
      for (std::size_t p = 0; p < poses.size(); ++p) {
        Rng scalar_noise(17);
        const Image scalar =
            RenderViewWithKernel(terrain, camera, poses[p], &scalar_noise, RenderKernel::kScalar);
        for (const RenderKernel kernel : AvailableRenderKernels()) {
          Rng noise(17);
          const Image image = RenderViewWithKernel(terrain, camera, poses[p], &noise, kernel);
          EXPECT_EQ(image.pixels, scalar.pixels)
              << KernelName(kernel) << ", " << bands << " bands, " << spec.width_px << "x"
              << spec.height_px << "x" << spec.channels << ", pose " << p;
        }
      }
    }
  }
}

TEST(RenderLanes, EveryKernelDrawsTheScalarDeviates) {
  for (const int pairs : {1, 13, kMaxNormalPairs}) {
    std::uint64_t scalar_counter = 0x1234567890abcdefULL;
    std::vector<double> scalar(2 * static_cast<std::size_t>(pairs));
    DrawNormalPairs(RenderKernel::kScalar, &scalar_counter, pairs, scalar.data());
    for (const RenderKernel kernel : AvailableRenderKernels()) {
      std::uint64_t counter = 0x1234567890abcdefULL;
      std::vector<double> deviates(scalar.size());
      DrawNormalPairs(kernel, &counter, pairs, deviates.data());
      EXPECT_EQ(counter, scalar_counter) << KernelName(kernel) << ", " << pairs << " pairs";
      EXPECT_EQ(deviates, scalar) << KernelName(kernel) << ", " << pairs << " pairs";
    }
  }
  // The draws are standard normal: mean 0 and spread 1 within their sampling error.
  std::uint64_t counter = 7;
  std::vector<double> deviates(2 * kMaxNormalPairs);
  double sum = 0.0, sum_sq = 0.0;
  const int batches = 200;
  for (int b = 0; b < batches; ++b) {
    DrawNormalPairs(AvailableRenderKernels().front(), &counter, kMaxNormalPairs, deviates.data());
    for (const double d : deviates) {
      sum += d;
      sum_sq += d * d;
    }
  }
  const double n = static_cast<double>(batches) * deviates.size();
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(std::sqrt(sum_sq / n), 1.0, 0.01);
}

TEST(RenderLanes, EveryKernelQuantisesTheScalarLevels) {
  // Levels below 0, above 255, at the rounding boundaries and in between, runs of every length up
  // to past two blocks of eight.
  std::vector<double> values, deviates;
  for (int i = 0; i < 41; ++i) {
    values.push_back(-20.0 + 7.0 * i + (i % 4 == 0 ? 0.5 : 0.0));
    deviates.push_back(std::sin(1.7 * i) * 3.0);
  }
  for (const double stddev : {0.0, 2.0}) {
    for (int n = 1; n <= static_cast<int>(values.size()); ++n) {
      for (const bool noisy : {false, true}) {
        const double* d = noisy ? deviates.data() : nullptr;
        std::vector<std::uint8_t> scalar(n);
        QuantiseLevels(RenderKernel::kScalar, values.data(), d, stddev, n, scalar.data());
        for (const RenderKernel kernel : AvailableRenderKernels()) {
          std::vector<std::uint8_t> out(n);
          QuantiseLevels(kernel, values.data(), d, stddev, n, out.data());
          EXPECT_EQ(out, scalar) << KernelName(kernel) << ", n " << n;
        }
      }
    }
  }
}

}  // namespace
}  // namespace aeroasis::render_internal
