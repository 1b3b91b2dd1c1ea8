#include "render_lanes.hpp"

#include <Eigen/Core>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <limits>

// The vector kernels need GCC's target regions and vector extensions; elsewhere (clang's fuzz
// build, other architectures) the scalar renderer is the only one.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#include <immintrin.h>
#define AEROASIS_RENDER_LANES 1
#endif

namespace aeroasis::render_internal {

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
void Run(const LaneFrame& frame, int v0, double* guess_z, double* values, std::uint8_t* hits) {
  CastAndShade(frame, v0, guess_z, values, hits);
}
}  // namespace lanes4
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx512f")
namespace lanes8 {
namespace {
#define AEROASIS_LANES 8
#include "render_lanes.inc"
#undef AEROASIS_LANES
}  // namespace
void Run(const LaneFrame& frame, int v0, double* guess_z, double* values, std::uint8_t* hits) {
  CastAndShade(frame, v0, guess_z, values, hits);
}
}  // namespace lanes8
#pragma GCC pop_options
#endif

std::vector<RenderKernel> AvailableRenderKernels() {
  std::vector<RenderKernel> kernels;
#ifdef AEROASIS_RENDER_LANES
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) kernels.push_back(RenderKernel::kAvx512);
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

void CastAndShadeRows(RenderKernel kernel, const LaneFrame& frame, int v0, double* guess_z,
                      double* values, std::uint8_t* hits) {
  switch (kernel) {
#ifdef AEROASIS_RENDER_LANES
    case RenderKernel::kAvx512:
      lanes8::Run(frame, v0, guess_z, values, hits);
      return;
    case RenderKernel::kAvx2:
      lanes4::Run(frame, v0, guess_z, values, hits);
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

}  // namespace aeroasis::render_internal
