#pragma once
// The camera renderer's per-pixel work in SIMD lanes, internal to camera.cpp (and its test): the
// ray casts and shading of several rows at once (one row per lane), the pixel noise's deviates and
// the quantisation of levels to 8 bits. Each lane performs the scalar renderer's IEEE operations in
// the scalar order (no fused multiply-adds: camera.cpp and render_lanes.cpp are built with
// -ffp-contract=off; logarithms stay libm's), so every kernel renders the same frames, bit for bit,
// as the scalar one. The kernel is chosen at run time from what the CPU has: AVX-512 (eight lanes),
// AVX2 (four).
#include <cstdint>
#include <vector>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/sim/camera.hpp"
#include "aeroasis/sim/terrain.hpp"

namespace aeroasis::render_internal {

enum class RenderKernel { kScalar, kAvx2, kAvx512 };

// A surface cell's floats: elevation, slope east, slope north, then the albedo bands.
constexpr int kCellElevation = 0;
constexpr int kCellSlopeEast = 1;
constexpr int kCellSlopeNorth = 2;
constexpr int kCellAlbedo = 3;
// Floats past the last cell that a lane kernel may read (and ignore): the surface's allocation
// holds them.
constexpr int kCellPadding = 16;

// The kernels this CPU can run, the fastest first (kScalar always, last).
std::vector<RenderKernel> AvailableRenderKernels();

// Rows a kernel casts at once (its lanes).
int RowsInFlight(RenderKernel kernel);

// What a frame's lane kernel reads: the camera's rays, the full-resolution surface cells and the
// shading constants. Only for frames whose every pixel is finer than a terrain cell (no ground
// pyramid).
struct LaneFrame {
  int width = 0;  // pixels per row
  double origin[3] = {0.0, 0.0, 0.0};
  // The (unnormalised) ray of pixel (u, v) is d0 + u * d_du + v * d_dv, per component.
  double d0[3] = {0.0, 0.0, 0.0};
  double d_du[3] = {0.0, 0.0, 0.0};
  double d_dv[3] = {0.0, 0.0, 0.0};
  double west = 0.0, north = 0.0, east = 0.0, south = 0.0, inv_res = 0.0;
  double tolerance_m = 0.0;  // a search converges where the ray is this close to the ground
  const float* cells = nullptr;
  int cell_stride = 0;                                 // floats per cell
  int row_stride = 0;                                  // floats per grid row
  int lo_col = 0, lo_row = 0, hi_col = 0, hi_row = 0;  // the cells samples clamp to
  int bands = 1;
  int channels = 1;
  double sun[3] = {0.0, 0.0, 1.0};
  double ambient = 0.0, diffuse = 0.0, shade_norm = 1.0;
  const Terrain* terrain = nullptr;  // the exact march, where a search does not converge
};

// Pixels 1 .. width - 1 of rows v0 .. v0 + RowsInFlight(kernel) - 1, each pixel's search starting
// at the height of its left neighbour's hit (guess_z[lane]: row v0 + lane's, updated as the row
// goes), as the scalar renderer casts them. For each pixel hits[lane * width + u] says whether it
// met the map, and values[(lane * width + u) * channels + c] holds its channels before noise.
// kernel must be one of AvailableRenderKernels() other than kScalar.
void CastAndShadeRows(RenderKernel kernel, const LaneFrame& frame, int v0, double* guess_z,
                      double* values, std::uint8_t* hits);

// Standard normal deviates by Marsaglia's polar method from a splitmix64 stream: the candidate
// pairs from *counter on (two counts each) until `pairs` are accepted, *counter left past the last
// one used, giving 2 * pairs deviates (x then y of each pair); pairs <= kMaxNormalPairs. Every
// kernel draws the same ones.
constexpr int kMaxNormalPairs = 256;
void DrawNormalPairs(RenderKernel kernel, std::uint64_t* counter, int pairs, double* deviates);

// Pixel levels of n channel values, plus stddev times a deviate each where deviates is not null,
// clamped to [0, 255] and rounded to 8 bits.
void QuantiseLevels(RenderKernel kernel, const double* values, const double* deviates,
                    double stddev, int n, std::uint8_t* out);

// One frame rendered with the given kernel (kScalar: the scalar renderer throughout), for the
// test that every kernel renders the scalar renderer's frames.
Image RenderViewWithKernel(const Terrain& terrain, const CameraModel& camera,
                           const Pose& vehicle_pose, Rng* noise, RenderKernel kernel);

}  // namespace aeroasis::render_internal
