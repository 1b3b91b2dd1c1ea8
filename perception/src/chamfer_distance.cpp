#include "chamfer_distance.hpp"

#include <algorithm>
#include <cassert>
#include <climits>
#include <cmath>
#include <cstdint>
#include <vector>

namespace aeroasis::feature_detail {

namespace {

constexpr int kShift = 16;
// OpenCV's clamp of the result.
constexpr std::int32_t kMaxDistance = INT_MAX >> 2;
// What lies beyond the image, and the cap of every intermediate value: above kMaxDistance, so a
// path through it never beats a real one and clamps to kMaxDistance as OpenCV's larger sentinel
// does; small enough that a step from it stays a positive int32.
constexpr std::int32_t kBeyond = INT_MAX >> 1;

// The fixed-point step of a float weight, rounded as OpenCV rounds it (to nearest, ties even).
std::int32_t Step(float weight) {
  return static_cast<std::int32_t>(std::lrint(weight * static_cast<float>(1 << kShift)));
}

}  // namespace

void ChamferDistance(const cv::Mat& zeros, cv::Mat* distance) {
  assert(zeros.type() == CV_8U);
  const int width = zeros.cols, height = zeros.rows;
  const std::int32_t axial = Step(0.955f), diagonal = Step(1.3693f);
  // Rows with a column of kBeyond on either side.
  const std::size_t stride = static_cast<std::size_t>(width) + 2;
  std::vector<std::int32_t> buffer(stride * (static_cast<std::size_t>(height) + 2), kBeyond);
  std::vector<std::int32_t> from_rows(static_cast<std::size_t>(width));
  auto row = [&](int y) { return buffer.data() + (static_cast<std::size_t>(y) + 1) * stride + 1; };
  // Forward: from the row above (up-left, up, up-right), then from the left.
  for (int y = 0; y < height; ++y) {
    const std::uint8_t* src = zeros.ptr<std::uint8_t>(y);
    const std::int32_t* up = row(y - 1);
    std::int32_t* t = row(y);
    for (int x = 0; x < width; ++x) {
      const std::int32_t best =
          std::min({up[x - 1] + diagonal, up[x] + axial, up[x + 1] + diagonal});
      from_rows[x] = std::min(best, kBeyond);
    }
    std::int32_t left = kBeyond;
    for (int x = 0; x < width; ++x) {
      left = src[x] == 0 ? 0 : std::min(from_rows[x], left + axial);
      t[x] = left;
    }
  }
  // Backward: from the row below (down-right, down, down-left), then from the right.
  distance->create(height, width, CV_32F);
  const float scale = 1.0f / static_cast<float>(1 << kShift);
  for (int y = height - 1; y >= 0; --y) {
    const std::int32_t* down = row(y + 1);
    std::int32_t* t = row(y);
    for (int x = 0; x < width; ++x) {
      const std::int32_t best =
          std::min({t[x], down[x + 1] + diagonal, down[x] + axial, down[x - 1] + diagonal});
      from_rows[x] = std::min(best, kBeyond);
    }
    float* out = distance->ptr<float>(y);
    std::int32_t right = kBeyond;
    for (int x = width - 1; x >= 0; --x) {
      right = std::min(from_rows[x], right + axial);
      t[x] = right;
      out[x] = static_cast<float>(std::min(right, kMaxDistance)) * scale;
    }
  }
}

}  // namespace aeroasis::feature_detail
