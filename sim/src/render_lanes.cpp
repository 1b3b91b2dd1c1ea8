#include "render_lanes.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include "aeroasis/core/random.hpp"

// The vector kernels need GCC's target regions and vector extensions; elsewhere (clang's fuzz
// build, other architectures) the scalar renderer is the only one.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#include <immintrin.h>
#define AEROASIS_RENDER_LANES 1
#endif

namespace aeroasis::render_internal {
namespace {

// A polar-method candidate coordinate in [-1, 1) from a count of the stream.
inline double PolarCoordinate(std::uint64_t count) {
  return static_cast<double>(Mix64(count) >> 11) * 0x1.0p-52 - 1.0;
}

// The scalar forms, also the vector kernels' tails.
inline std::uint8_t Level(double value, const double* deviate, double stddev) {
  double level = value;
  if (deviate != nullptr) level += stddev * *deviate;
  return static_cast<std::uint8_t>(std::clamp(level, 0.0, 255.0) + 0.5);
}

void DrawNormalPairsScalar(std::uint64_t* counter, int pairs, double* deviates) {
  // Every candidate is written and the count advances only past accepted ones: no branch on the
  // (random) rejection. The logarithms and roots then do not wait on one another.
  assert(pairs <= kMaxNormalPairs);
  std::array<double, kMaxNormalPairs> xs, ys, ss;
  std::uint64_t c = *counter;
  for (int i = 0; i < pairs;) {
    const double x = PolarCoordinate(c);
    const double y = PolarCoordinate(c + 1);
    c += 2;
    const double s = x * x + y * y;
    xs[i] = x;
    ys[i] = y;
    ss[i] = s;
    i += static_cast<int>(s < 1.0) & static_cast<int>(s != 0.0);
  }
  for (int i = 0; i < pairs; ++i) {
    const double f = std::sqrt(-2.0 * std::log(ss[i]) / ss[i]);
    deviates[2 * i] = xs[i] * f;
    deviates[2 * i + 1] = ys[i] * f;
  }
  *counter = c;
}

}  // namespace

#ifdef AEROASIS_RENDER_LANES
// No "fma" in either target: the lanes must round every product and sum as the scalar code does.
#pragma GCC push_options
#pragma GCC target("avx2")
namespace lanes4 {
namespace {
#define AEROASIS_LANES 4
#include "render_lanes.inc"
#undef AEROASIS_LANES
}  // namespace
}  // namespace lanes4
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx512f,avx512dq")
namespace lanes8 {
namespace {
#define AEROASIS_LANES 8
#include "render_lanes.inc"
#undef AEROASIS_LANES
}  // namespace
}  // namespace lanes8
#pragma GCC pop_options
#endif

std::vector<RenderKernel> AvailableRenderKernels() {
  std::vector<RenderKernel> kernels;
#ifdef AEROASIS_RENDER_LANES
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq")) {
    kernels.push_back(RenderKernel::kAvx512);
  }
  if (__builtin_cpu_supports("avx2")) kernels.push_back(RenderKernel::kAvx2);
#endif
  kernels.push_back(RenderKernel::kScalar);
  return kernels;
}

int RowsInFlight(RenderKernel kernel) {
  switch (kernel) {
    case RenderKernel::kAvx512:
      return 8;
    case RenderKernel::kAvx2:
    case RenderKernel::kScalar:
      break;
  }
  return 4;
}

// Without the vector kernels (see above) the arguments go unused.
void CastAndShadeRows(RenderKernel kernel, [[maybe_unused]] const LaneFrame& frame,
                      [[maybe_unused]] int v0, [[maybe_unused]] double* guess_z,
                      [[maybe_unused]] double* values, [[maybe_unused]] std::uint8_t* hits) {
  switch (kernel) {
#ifdef AEROASIS_RENDER_LANES
    case RenderKernel::kAvx512:
      lanes8::CastAndShade(frame, v0, guess_z, values, hits);
      return;
    case RenderKernel::kAvx2:
      lanes4::CastAndShade(frame, v0, guess_z, values, hits);
      return;
#else
    case RenderKernel::kAvx512:
    case RenderKernel::kAvx2:
#endif
    case RenderKernel::kScalar:
      break;
  }
  assert(false && "not a lane kernel of this CPU (AvailableRenderKernels)");
}

void DrawNormalPairs(RenderKernel kernel, std::uint64_t* counter, int pairs, double* deviates) {
  switch (kernel) {
#ifdef AEROASIS_RENDER_LANES
    case RenderKernel::kAvx512:
      lanes8::DrawPolar(counter, pairs, deviates);
      return;
    case RenderKernel::kAvx2:
      lanes4::DrawPolar(counter, pairs, deviates);
      return;
#else
    case RenderKernel::kAvx512:
    case RenderKernel::kAvx2:
#endif
    case RenderKernel::kScalar:
      break;
  }
  DrawNormalPairsScalar(counter, pairs, deviates);
}

void QuantiseLevels(RenderKernel kernel, const double* values, const double* deviates,
                    double stddev, int n, std::uint8_t* out) {
  switch (kernel) {
#ifdef AEROASIS_RENDER_LANES
    case RenderKernel::kAvx512:
      lanes8::QuantiseLanes(values, deviates, stddev, n, out);
      return;
    case RenderKernel::kAvx2:
      lanes4::QuantiseLanes(values, deviates, stddev, n, out);
      return;
#else
    case RenderKernel::kAvx512:
    case RenderKernel::kAvx2:
#endif
    case RenderKernel::kScalar:
      break;
  }
  for (int j = 0; j < n; ++j) {
    out[j] = Level(values[j], deviates != nullptr ? &deviates[j] : nullptr, stddev);
  }
}

}  // namespace aeroasis::render_internal
