#include "aeroasis/sim/camera.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "render_lanes.hpp"

namespace aeroasis {

using render_internal::RenderKernel;

CameraModel CameraModel::DownLooking(const CameraSpec& spec) {
  // The scenario loader validates camera specs; reaching here with a bad one is a bug.
  assert(spec.width_px > 0 && spec.height_px > 0);
  assert(spec.hfov_deg > 0.0 && spec.hfov_deg < 180.0);
  assert(spec.channels == 1 || spec.channels == 3);
  CameraModel model;
  model.intrinsics.width_px = spec.width_px;
  model.intrinsics.height_px = spec.height_px;
  model.intrinsics.fx_px = 0.5 * spec.width_px / std::tan(0.5 * DegToRad(spec.hfov_deg));
  model.intrinsics.fy_px = model.intrinsics.fx_px;
  model.intrinsics.cx_px = 0.5 * (spec.width_px - 1);
  model.intrinsics.cy_px = 0.5 * (spec.height_px - 1);
  model.rotation_body_from_camera = NadirRotationBodyFromCamera();
  model.channels = spec.channels;
  model.noise_stddev = spec.noise_stddev;
  return model;
}

std::optional<Eigen::Vector2d> CameraModel::Project(const Pose& vehicle_pose,
                                                    const Eigen::Vector3d& point_enu_m) const {
  const Eigen::Matrix3d enu_from_camera =
      RotationEnuFromBody(vehicle_pose.attitude) * rotation_body_from_camera;
  const Eigen::Vector3d p =
      enu_from_camera.transpose() * (point_enu_m - vehicle_pose.position_enu_m);
  if (p.z() <= 1e-9) return std::nullopt;
  const CameraIntrinsics& k = intrinsics;
  const Eigen::Vector2d pixel(k.fx_px * p.x() / p.z() + k.cx_px, k.fy_px * p.y() / p.z() + k.cy_px);
  // Pixel centres are integers, so the image spans half a pixel beyond the outer centres.
  if (pixel.x() < -0.5 || pixel.x() > k.width_px - 0.5 || pixel.y() < -0.5 ||
      pixel.y() > k.height_px - 0.5) {
    return std::nullopt;
  }
  return pixel;
}

Eigen::Vector3d CameraModel::RayEnu(const Pose& vehicle_pose, const Eigen::Vector2d& pixel) const {
  const CameraIntrinsics& k = intrinsics;
  const Eigen::Vector3d ray_camera((pixel.x() - k.cx_px) / k.fx_px, (pixel.y() - k.cy_px) / k.fy_px,
                                   1.0);
  return (RotationEnuFromBody(vehicle_pose.attitude) * rotation_body_from_camera * ray_camera)
      .normalized();
}

namespace {

// Diffuse light dominates under Titan's haze; a fixed sun from the north-west, 40 degrees up (the
// cartographic convention, so relief reads as raised) adds the slope shading.
constexpr double kAmbient = 0.35;
constexpr double kSunAzimuthDeg = 315.0;
constexpr double kSunElevationDeg = 40.0;
// Levels of the ground pyramid beyond this (cells of 2^8 = 256 base cells) are never worth it.
constexpr int kMaxPyramidLevel = 8;

struct Taps {
  int c0, c1, r0, r1;
  float fc, fr;
};

// Bilinear taps for a point given in base-cell units (x = (east - west) / res), clamped at the
// grid border like Terrain's own samplers.
inline Taps TapsAt(double x, double y, int cols, int rows) {
  x = std::clamp(x - 0.5, 0.0, static_cast<double>(cols - 1));
  y = std::clamp(y - 0.5, 0.0, static_cast<double>(rows - 1));
  Taps t;
  t.c0 = static_cast<int>(x);
  t.r0 = static_cast<int>(y);
  t.c1 = std::min(t.c0 + 1, cols - 1);
  t.r1 = std::min(t.r0 + 1, rows - 1);
  t.fc = static_cast<float>(x - t.c0);
  t.fr = static_cast<float>(y - t.r0);
  return t;
}

// Box-filtered albedo and elevation over the part of the map in view, one grid per power-of-two
// level, so a pixel that covers many cells sees their average instead of an aliased point sample,
// plus each level's slope (central differences one cell either side), so its shading comes from
// the relief at its own scale, read from the same cache lines. Built per render over the visible
// region only: one pass over the cells that are seen.
class GroundPyramid {
 public:
  // Levels first_level..max_level of the cells [col0, col1) x [row0, row1); the first level is
  // averaged straight from the base grid, so no pass is spent on finer levels no pixel needs.
  GroundPyramid(const Terrain& terrain, int col0, int row0, int col1, int row1, int first_level,
                int max_level)
      : bands_(terrain.bands()), stride_(terrain.bands() + 3), first_level_(first_level) {
    assert(1 <= first_level && first_level < max_level);
    const int align = 1 << max_level;
    col0_ = col0 / align * align;
    row0_ = row0 / align * align;
    const int span_cols = col1 - col0_;
    const int span_rows = row1 - row0_;
    for (int level = first_level; level <= max_level; ++level) {
      Level out;
      out.cols = std::max(1, (span_cols + (1 << level) - 1) >> level);
      out.rows = std::max(1, (span_rows + (1 << level) - 1) >> level);
      out.data.reset(new float[static_cast<std::size_t>(out.cols) * out.rows * stride_]);
      if (level == first_level) {
        AverageBase(terrain, level, out);
      } else {
        AverageFiner(levels_.back(), out);
      }
      FillSlopes(out, terrain.resolution_m() * (1 << level));
      levels_.push_back(std::move(out));
    }
  }

  int first_level() const { return first_level_; }
  int max_level() const { return first_level_ + static_cast<int>(levels_.size()) - 1; }

  // Bilinear albedo (all bands) and slope (east, north) of one level at a point in base-cell
  // units.
  void SampleAlbedoAndSlope(int level, double x, double y, float* albedo,
                            Eigen::Vector2d* slope) const {
    const Corners k = CornersAt(level, x, y);
    for (int b = 0; b < bands_; ++b) albedo[b] = k.Blend(b);
    *slope = {k.Blend(bands_ + 1), k.Blend(bands_ + 2)};
  }

  // Bilinear mean elevation of one level at a point in base-cell units.
  float SampleElevation(int level, double x, double y) const {
    return CornersAt(level, x, y).Blend(bands_);
  }

 private:
  struct Level {
    int cols = 0, rows = 0;
    std::unique_ptr<float[]> data;
  };
  struct Corners {
    const float *p00, *p10, *p01, *p11;
    float fc, fr;
    float Blend(int channel) const {
      const float top = p00[channel] + fc * (p10[channel] - p00[channel]);
      const float bottom = p01[channel] + fc * (p11[channel] - p01[channel]);
      return top + fr * (bottom - top);
    }
  };

  // Box average of 2^level x 2^level base cells per cell, accumulated one base row at a time so
  // the base grid is read once, in order. Cells beyond the map's edge repeat the border, as the
  // samplers clamp.
  void AverageBase(const Terrain& terrain, int level, Level& out) const {
    const int block = 1 << level;
    const float weight = 1.0F / static_cast<float>(block * block);
    const int last_col = terrain.cols() - 1;
    const int last_row = terrain.rows() - 1;
    std::vector<float> sums(static_cast<std::size_t>(out.cols) * (bands_ + 1));
    for (int j = 0; j < out.rows; ++j) {
      std::fill(sums.begin(), sums.end(), 0.0F);
      for (int dr = 0; dr < block; ++dr) {
        const int r = std::min(row0_ + j * block + dr, last_row);
        for (int i = 0; i < out.cols; ++i) {
          float* sum = &sums[static_cast<std::size_t>(i) * (bands_ + 1)];
          for (int dc = 0; dc < block; ++dc) {
            const int c = std::min(col0_ + i * block + dc, last_col);
            for (int b = 0; b < bands_; ++b) sum[b] += terrain.albedo(c, r, b);
            sum[bands_] += terrain.elevation(c, r);
          }
        }
      }
      for (int i = 0; i < out.cols; ++i) {
        float* cell = &out.data[(static_cast<std::size_t>(j) * out.cols + i) * stride_];
        const float* sum = &sums[static_cast<std::size_t>(i) * (bands_ + 1)];
        for (int channel = 0; channel <= bands_; ++channel) cell[channel] = sum[channel] * weight;
      }
    }
  }

  // 2 x 2 average of the next finer level (its border repeated where it has an odd size).
  void AverageFiner(const Level& in, Level& out) const {
    for (int j = 0; j < out.rows; ++j) {
      const int ra = std::min(2 * j, in.rows - 1);
      const int rb = std::min(ra + 1, in.rows - 1);
      for (int i = 0; i < out.cols; ++i) {
        const int ca = std::min(2 * i, in.cols - 1);
        const int cb = std::min(ca + 1, in.cols - 1);
        auto at = [&](int c, int r) {
          return &in.data[(static_cast<std::size_t>(r) * in.cols + c) * stride_];
        };
        const float *p00 = at(ca, ra), *p10 = at(cb, ra), *p01 = at(ca, rb), *p11 = at(cb, rb);
        float* cell = &out.data[(static_cast<std::size_t>(j) * out.cols + i) * stride_];
        for (int channel = 0; channel <= bands_; ++channel) {
          cell[channel] = 0.25F * (p00[channel] + p10[channel] + p01[channel] + p11[channel]);
        }
      }
    }
  }

  void FillSlopes(Level& l, double cell_m) const {
    auto z = [&](int c, int r) {
      return l.data[(static_cast<std::size_t>(r) * l.cols + c) * stride_ + bands_];
    };
    for (int j = 0; j < l.rows; ++j) {
      const int north = std::max(0, j - 1), south = std::min(l.rows - 1, j + 1);
      for (int i = 0; i < l.cols; ++i) {
        const int west = std::max(0, i - 1), east = std::min(l.cols - 1, i + 1);
        float* cell = &l.data[(static_cast<std::size_t>(j) * l.cols + i) * stride_];
        cell[bands_ + 1] =
            east > west ? static_cast<float>((z(east, j) - z(west, j)) / ((east - west) * cell_m))
                        : 0.0F;
        cell[bands_ + 2] =
            south > north
                ? static_cast<float>((z(i, north) - z(i, south)) / ((south - north) * cell_m))
                : 0.0F;
      }
    }
  }

  Corners CornersAt(int level, double x, double y) const {
    const Level& l = levels_[level - first_level_];
    const double scale = 1.0 / (1 << level);
    const Taps t = TapsAt((x - col0_) * scale, (y - row0_) * scale, l.cols, l.rows);
    auto at = [&](int c, int r) {
      return &l.data[(static_cast<std::size_t>(r) * l.cols + c) * stride_];
    };
    return {at(t.c0, t.r0), at(t.c1, t.r0), at(t.c0, t.r1), at(t.c1, t.r1), t.fc, t.fr};
  }

  int bands_;
  int stride_;  // albedo bands, then elevation, slope east, slope north
  int first_level_;
  int col0_ = 0, row0_ = 0;  // base cell at the origin of every level
  std::vector<Level> levels_;
};

// Bilinear elevation like Terrain::ElevationAt, inlined here with the divisions hoisted out: the
// render samples it about eight times per pixel.
class ElevationSampler {
 public:
  explicit ElevationSampler(const Terrain& terrain)
      : terrain_(terrain),
        west_m_(terrain.west_m()),
        north_m_(terrain.north_m()),
        inv_res_(1.0 / terrain.resolution_m()),
        cols_(terrain.cols()),
        rows_(terrain.rows()) {}

  double At(double east_m, double north_m) const {
    const Taps t =
        TapsAt((east_m - west_m_) * inv_res_, (north_m_ - north_m) * inv_res_, cols_, rows_);
    const float z00 = terrain_.elevation(t.c0, t.r0);
    const float z10 = terrain_.elevation(t.c1, t.r0);
    const float z01 = terrain_.elevation(t.c0, t.r1);
    const float z11 = terrain_.elevation(t.c1, t.r1);
    const float top = z00 + t.fc * (z10 - z00);
    const float bottom = z01 + t.fc * (z11 - z01);
    return top + t.fr * (bottom - top);
  }

 private:
  const Terrain& terrain_;
  double west_m_, north_m_, inv_res_;
  int cols_, rows_;
};

// The full-resolution surface as the renders read it: per cell its elevation, its slope (east,
// north: the central difference one cell either side, clamped at the border like the samplers)
// and its albedo bands, interleaved so a pixel's ray cast and shading read the same cache lines.
// Sampled bilinearly, the cell slopes are the slope of the bilinear surface by differences one
// cell either side of any point, so a pixel finer than a cell is shaded from one lookup instead
// of four elevation samples. Filled tile by tile when a frame first sees a tile; the grid is
// allocated uninitialised, so the tiles no frame sees never take memory.
class SurfaceCells {
 public:
  explicit SurfaceCells(const Terrain& terrain)
      : terrain_(terrain),
        cols_(terrain.cols()),
        rows_(terrain.rows()),
        bands_(terrain.bands()),
        stride_(kAlbedo + terrain.bands()),
        tile_cols_((terrain.cols() + kTile - 1) / kTile),
        tile_rows_((terrain.rows() + kTile - 1) / kTile),
        cells_(new float[static_cast<std::size_t>(terrain.cols()) * terrain.rows() *
                             (kAlbedo + terrain.bands()) +
                         render_internal::kCellPadding]),
        tile_ready_(static_cast<std::size_t>(tile_cols_) * tile_rows_, false) {}

  static constexpr int kElevation = render_internal::kCellElevation;
  static constexpr int kSlopeEast = render_internal::kCellSlopeEast;
  static constexpr int kSlopeNorth = render_internal::kCellSlopeNorth;
  static constexpr int kAlbedo = render_internal::kCellAlbedo;

  // Fills the tiles covering the cells [col0, col1) x [row0, row1) that are not filled yet, and
  // makes them the ones sampled until the next call: samples clamp to the tiles covered, so no
  // read ever reaches a tile not filled.
  void Prepare(int col0, int row0, int col1, int row1) {
    assert(0 <= col0 && col0 < col1 && col1 <= cols_ && 0 <= row0 && row0 < row1 && row1 <= rows_);
    const int tc0 = col0 / kTile, tc1 = (col1 - 1) / kTile;
    const int tr0 = row0 / kTile, tr1 = (row1 - 1) / kTile;
    for (int tr = tr0; tr <= tr1; ++tr) {
      for (int tc = tc0; tc <= tc1; ++tc) {
        const std::size_t index = static_cast<std::size_t>(tr) * tile_cols_ + tc;
        if (!tile_ready_[index]) FillTile(tc, tr);
        tile_ready_[index] = true;
      }
    }
    lo_col_ = tc0 * kTile;
    lo_row_ = tr0 * kTile;
    hi_col_ = std::min(cols_, (tc1 + 1) * kTile) - 1;
    hi_row_ = std::min(rows_, (tr1 + 1) * kTile) - 1;
  }

  int bands() const { return bands_; }

  // The prepared cells as the lane kernels read them; false where their offsets do not fit the
  // kernels' 32-bit lanes.
  bool Describe(render_internal::LaneFrame* frame) const {
    if (static_cast<double>(cols_) * rows_ * stride_ >= std::numeric_limits<std::int32_t>::max()) {
      return false;
    }
    frame->cells = cells_.get();
    frame->cell_stride = stride_;
    frame->row_stride = cols_ * stride_;
    frame->lo_col = lo_col_;
    frame->lo_row = lo_row_;
    frame->hi_col = hi_col_;
    frame->hi_row = hi_row_;
    return true;
  }

  // Bilinear taps of a point in base-cell units (x = (east - west) / res), clamped like
  // Terrain's samplers (and to the prepared tiles, which every hit lies within).
  Taps TapsOf(double x, double y) const {
    x = std::clamp(x - 0.5, static_cast<double>(lo_col_), static_cast<double>(hi_col_));
    y = std::clamp(y - 0.5, static_cast<double>(lo_row_), static_cast<double>(hi_row_));
    Taps t;
    t.c0 = static_cast<int>(x);
    t.r0 = static_cast<int>(y);
    t.c1 = std::min(t.c0 + 1, hi_col_);
    t.r1 = std::min(t.r0 + 1, hi_row_);
    t.fc = static_cast<float>(x - t.c0);
    t.fr = static_cast<float>(y - t.r0);
    return t;
  }

  // Bilinear elevation at a point in base-cell units: the arithmetic of Terrain::ElevationAt in
  // float, as the ray casts need it.
  float ElevationAt(double x, double y) const {
    const Taps t = TapsOf(x, y);
    const float z00 = Cell(t.c0, t.r0)[kElevation];
    const float z10 = Cell(t.c1, t.r0)[kElevation];
    const float z01 = Cell(t.c0, t.r1)[kElevation];
    const float z11 = Cell(t.c1, t.r1)[kElevation];
    const float top = z00 + t.fc * (z10 - z00);
    const float bottom = z01 + t.fc * (z11 - z01);
    return top + t.fr * (bottom - top);
  }

  // Bilinear albedo (all bands) and full-resolution slope at a point in base-cell units.
  void SampleAlbedoAndSlope(double x, double y, float* albedo, Eigen::Vector2d* slope) const {
    const Taps t = TapsOf(x, y);
    const float* p00 = Cell(t.c0, t.r0);
    const float* p10 = Cell(t.c1, t.r0);
    const float* p01 = Cell(t.c0, t.r1);
    const float* p11 = Cell(t.c1, t.r1);
    auto blend = [&](int channel) {
      const float top = p00[channel] + t.fc * (p10[channel] - p00[channel]);
      const float bottom = p01[channel] + t.fc * (p11[channel] - p01[channel]);
      return top + t.fr * (bottom - top);
    };
    for (int b = 0; b < bands_; ++b) albedo[b] = blend(kAlbedo + b);
    *slope = {blend(kSlopeEast), blend(kSlopeNorth)};
  }

 private:
  static constexpr int kTile = 64;

  const float* Cell(int col, int row) const {
    return &cells_[(static_cast<std::size_t>(row) * cols_ + col) * stride_];
  }

  void FillTile(int tile_col, int tile_row) {
    const double two_cells_m = 2.0 * terrain_.resolution_m();
    const int col_end = std::min(cols_, (tile_col + 1) * kTile);
    const int row_end = std::min(rows_, (tile_row + 1) * kTile);
    for (int r = tile_row * kTile; r < row_end; ++r) {
      const int north = std::max(0, r - 1), south = std::min(rows_ - 1, r + 1);
      for (int c = tile_col * kTile; c < col_end; ++c) {
        const int west = std::max(0, c - 1), east = std::min(cols_ - 1, c + 1);
        float* cell = &cells_[(static_cast<std::size_t>(r) * cols_ + c) * stride_];
        cell[kElevation] = terrain_.elevation(c, r);
        cell[kSlopeEast] = static_cast<float>(
            (terrain_.elevation(east, r) - terrain_.elevation(west, r)) / two_cells_m);
        cell[kSlopeNorth] = static_cast<float>(
            (terrain_.elevation(c, north) - terrain_.elevation(c, south)) / two_cells_m);
        for (int b = 0; b < bands_; ++b) cell[kAlbedo + b] = terrain_.albedo(c, r, b);
      }
    }
  }

  const Terrain& terrain_;
  int cols_, rows_, bands_, stride_;
  int tile_cols_, tile_rows_;
  std::unique_ptr<float[]> cells_;  // uninitialised until a tile is filled
  std::vector<bool> tile_ready_;
  int lo_col_ = 0, lo_row_ = 0, hi_col_ = 0, hi_row_ = 0;  // the prepared tiles' cells
};

void SampleBaseAlbedo(const Terrain& terrain, double x, double y, float* out) {
  const Taps t = TapsAt(x, y, terrain.cols(), terrain.rows());
  for (int b = 0; b < terrain.bands(); ++b) {
    const float a00 = terrain.albedo(t.c0, t.r0, b);
    const float a10 = terrain.albedo(t.c1, t.r0, b);
    const float a01 = terrain.albedo(t.c0, t.r1, b);
    const float a11 = terrain.albedo(t.c1, t.r1, b);
    const float top = a00 + t.fc * (a10 - a00);
    const float bottom = a01 + t.fc * (a11 - a01);
    out[b] = top + t.fr * (bottom - top);
  }
}

// The pixel noise's standard normal deviates (render_internal::DrawNormalPairs) from a stream
// seeded by one draw of the caller's Rng: a render needs up to a million of them, and this is
// several times cheaper than std::normal_distribution on the Mersenne Twister while staying
// reproducible per seed. Drawn a batch at a time, handed out in contiguous runs.
class GaussianSource {
 public:
  GaussianSource(Rng& rng, RenderKernel kernel) : counter_(rng.engine()()), kernel_(kernel) {}

  // The next deviates, at most n (n > 0) and at least one, contiguous; *taken says how many.
  const double* Take(int n, int* taken) {
    assert(n > 0);
    if (next_ == deviates_.size()) {
      render_internal::DrawNormalPairs(kernel_, &counter_, kPairs, deviates_.data());
      next_ = 0;
    }
    *taken = std::min(n, static_cast<int>(deviates_.size() - next_));
    const double* run = &deviates_[next_];
    next_ += *taken;
    return run;
  }

 private:
  static constexpr int kPairs = render_internal::kMaxNormalPairs;
  std::uint64_t counter_;
  RenderKernel kernel_;
  std::array<double, 2 * kPairs> deviates_;
  std::size_t next_ = 2 * kPairs;
};

// Slope (east, north) of the full-resolution surface by central differences h either side.
Eigen::Vector2d BaseSlope(const ElevationSampler& elevation, const Eigen::Vector3d& p, double h) {
  return {(elevation.At(p.x() + h, p.y()) - elevation.At(p.x() - h, p.y())) / (2.0 * h),
          (elevation.At(p.x(), p.y() + h) - elevation.At(p.x(), p.y() - h)) / (2.0 * h)};
}

// Footprint (metres) of one pixel on a horizontal plane through the hit: the larger of the ground
// steps to the next pixel right and down, from the derivative of o + t(u, v) d(u, v).
double PixelFootprintM(double t, const Eigen::Vector3d& d, const Eigen::Vector3d& d_du,
                       const Eigen::Vector3d& d_dv) {
  const Eigen::Vector3d step_u = t * (d_du - d * (d_du.z() / d.z()));
  const Eigen::Vector3d step_v = t * (d_dv - d * (d_dv.z() / d.z()));
  return std::max(step_u.head<2>().norm(), step_v.head<2>().norm());
}

// Rows cast in lock-step. Along a row each pixel's search starts from its neighbour's hit, a chain
// of dependent steps; past their first pixels the rows are independent, so the steps of this many
// rows interleave and their latencies overlap. Each row's arithmetic is unchanged.
constexpr int kRowsInFlight = 4;
// Rows of a block: the scalar lock-step's, or a lane kernel's (at most eight).
constexpr int kMaxRowsInFlight = 8;

// One pixel's ray and the state of its search for the ground.
struct PixelRay {
  Eigen::Vector3d d;  // unnormalised: t along it is the depth
  double footprint_per_depth = 0.0;
  int surface_level = 0;
  double t0 = 0.0, g0 = 0.0, t1 = 0.0, g1 = 0.0, t = 0.0;
  bool cast = false;         // below the horizon
  bool first_guess = false;  // converged at the first guess
  bool searching = false;
  bool converged = false;
  bool hit = false;  // met the map: point is the hit
  Eigen::Vector3d point;
};

Image RenderFrame(const Terrain& terrain, SurfaceCells& surface, const CameraModel& camera,
                  const Pose& vehicle_pose, Rng* noise, RenderKernel kernel) {
  const CameraIntrinsics& k = camera.intrinsics;
  assert(k.width_px > 0 && k.height_px > 0 && k.fx_px > 0.0 && k.fy_px > 0.0);
  assert(camera.channels == 1 || camera.channels == 3);
  const int width = k.width_px;
  const int height = k.height_px;
  Image image;
  image.width = width;
  image.height = height;
  image.channels = camera.channels;
  image.pixels.assign(static_cast<std::size_t>(width) * height * camera.channels, 0);

  const Eigen::Matrix3d enu_from_camera =
      RotationEnuFromBody(vehicle_pose.attitude) * camera.rotation_body_from_camera;
  const Eigen::Vector3d origin = vehicle_pose.position_enu_m;
  // The (unnormalised) ray of pixel (u, v) is d0 + u * d_du + v * d_dv; t along it is the depth.
  const Eigen::Vector3d d_du = enu_from_camera.col(0) / k.fx_px;
  const Eigen::Vector3d d_dv = enu_from_camera.col(1) / k.fy_px;
  const Eigen::Vector3d d0 = enu_from_camera.col(2) - k.cx_px * d_du - k.cy_px * d_dv;
  auto ray_of = [&](double u, double v) -> Eigen::Vector3d { return d0 + u * d_du + v * d_dv; };

  const double res = terrain.resolution_m();
  const double z_min = terrain.MinElevationM();
  const double z_max = terrain.MaxElevationM();

  // Local mean elevation of the scene from a few exact ray casts: the first guess for each row.
  double plane_z = 0.5 * (z_min + z_max);
  {
    double sum = 0.0;
    int count = 0;
    for (const auto& [fu, fv] : {std::pair{0.5, 0.5}, std::pair{0.1, 0.1}, std::pair{0.9, 0.1},
                                 std::pair{0.1, 0.9}, std::pair{0.9, 0.9}}) {
      if (const auto hit =
              terrain.IntersectRay(origin, ray_of(fu * (width - 1), fv * (height - 1)))) {
        sum += hit->z();
        ++count;
      }
    }
    if (count > 0) plane_z = sum / count;
  }

  // The visible region and the coarsest level of detail needed, from the image corners' rays
  // between the lowest and highest planes of the terrain (a plane's image of the pixel rectangle
  // is the quadrilateral of the corners, so the corners bound everything).
  int region_c0 = 0, region_r0 = 0, region_c1 = terrain.cols(), region_r1 = terrain.rows();
  double max_footprint_m = 0.0;
  {
    double e_lo = 1e300, e_hi = -1e300, n_lo = 1e300, n_hi = -1e300;
    bool bounded = true;
    for (const auto& [u, v] :
         {std::pair{-0.5, -0.5}, std::pair{width - 0.5, -0.5}, std::pair{-0.5, height - 0.5},
          std::pair{width - 0.5, height - 0.5}}) {
      const Eigen::Vector3d d = ray_of(u, v);
      if (d.z() > -1e-9) {
        bounded = false;
        max_footprint_m = 1e300;
        continue;
      }
      for (const double z : {z_min, z_max}) {
        // A camera below the highest cells may see ground from right beneath itself.
        const double t = std::max(0.0, (z - origin.z()) / d.z());
        const Eigen::Vector3d p = origin + t * d;
        e_lo = std::min(e_lo, p.x());
        e_hi = std::max(e_hi, p.x());
        n_lo = std::min(n_lo, p.y());
        n_hi = std::max(n_hi, p.y());
        max_footprint_m = std::max(max_footprint_m, PixelFootprintM(t, d, d_du, d_dv));
      }
    }
    if (bounded && e_lo <= e_hi) {
      region_c0 = std::clamp(static_cast<int>(std::floor((e_lo - terrain.west_m()) / res)) - 2, 0,
                             terrain.cols());
      region_c1 = std::clamp(static_cast<int>(std::ceil((e_hi - terrain.west_m()) / res)) + 2, 0,
                             terrain.cols());
      region_r0 = std::clamp(static_cast<int>(std::floor((terrain.north_m() - n_hi) / res)) - 2, 0,
                             terrain.rows());
      region_r1 = std::clamp(static_cast<int>(std::ceil((terrain.north_m() - n_lo) / res)) + 2, 0,
                             terrain.rows());
    }
  }
  // The finest level any pixel needs: the smallest footprint is where the ground is nearest, so
  // look over a grid of rays on the highest plane (with a margin for what the grid misses).
  double min_footprint_m = 1e300;
  for (int i = 0; i <= 8; ++i) {
    for (int j = 0; j <= 8; ++j) {
      const Eigen::Vector3d d = ray_of(i * (width - 1) / 8.0, j * (height - 1) / 8.0);
      const double t = (z_max - origin.z()) / d.z();
      if (d.z() < -1e-9 && t > 0.0) {
        min_footprint_m = std::min(min_footprint_m, PixelFootprintM(t, d, d_du, d_dv));
      }
    }
  }
  min_footprint_m = std::min(0.8 * min_footprint_m, max_footprint_m);
  const int max_level =
      max_footprint_m > res
          ? std::min(kMaxPyramidLevel,
                     static_cast<int>(std::ceil(std::log2(max_footprint_m / res))))
          : 0;
  const int first_level =
      min_footprint_m > 2.0 * res
          ? std::min(kMaxPyramidLevel - 1, static_cast<int>(std::log2(min_footprint_m / res)))
          : 1;
  const bool add_noise = noise != nullptr && camera.noise_stddev > 0.0;
  std::optional<GaussianSource> gauss;
  if (add_noise) gauss.emplace(*noise, kernel);
  if (region_c0 >= region_c1 || region_r0 >= region_r1) return image;  // the map is out of view
  surface.Prepare(region_c0, region_r0, region_c1, region_r1);
  std::optional<GroundPyramid> pyramid;
  if (max_level >= 1) {
    pyramid.emplace(terrain, region_c0, region_r0, region_c1, region_r1, first_level,
                    std::max(max_level, first_level + 1));
  }

  const double az = DegToRad(kSunAzimuthDeg);
  const double el = DegToRad(kSunElevationDeg);
  const Eigen::Vector3d sun(std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), std::sin(el));
  const double diffuse = 1.0 - kAmbient;
  // Flat ground renders at exactly its albedo; slopes toward the sun brighter, away darker.
  const double shade_norm = 1.0 / (kAmbient + diffuse * sun.z());

  const int bands = terrain.bands();
  const double inv_res = 1.0 / res;
  const double west = terrain.west_m();
  const double north = terrain.north_m();
  const double tolerance_m = 1e-3 + 1e-3 * res;
  const ElevationSampler elevation(terrain);
  const double east = terrain.east_m();
  const double south = terrain.south_m();

  // Height of the ray above the surface at depth t. It falls as t grows wherever the ray descends
  // faster than the ground rises, and there a secant search from the first guess converges in two
  // or three steps.
  auto gap = [&](const PixelRay& r, double t) {
    const double e = origin.x() + t * r.d.x();
    const double n = origin.y() + t * r.d.y();
    const double x = (e - west) * inv_res;
    const double y = (north - n) * inv_res;
    const double ground = r.surface_level > 0 ? pyramid->SampleElevation(r.surface_level, x, y)
                                              : surface.ElevationAt(x, y);
    return origin.z() + t * r.d.z() - ground;
  };

  // Pixel u of rows v0 .. v0 + n - 1, each searched from its own first guess (the height of its
  // neighbour's hit), step by step for all of them.
  auto cast = [&](int u, int v0, int n, const double* guess_z, PixelRay* rays) {
    for (int i = 0; i < n; ++i) {
      PixelRay& r = rays[i];
      r.d = ray_of(u, v0 + i);
      r.hit = false;
      r.searching = false;
      r.cast = r.d.z() <= -1e-9;  // at or above the horizon: black
      if (!r.cast) continue;
      // First guess: where the ray meets the level of the neighbouring pixel's hit.
      r.t0 = (guess_z[i] - origin.z()) / r.d.z();
      // The footprint grows linearly with depth along a given ray. Without a pyramid every
      // pixel is finer than a cell (the corners' footprints bound all others), and only the
      // full resolution is read.
      r.footprint_per_depth = pyramid ? PixelFootprintM(1.0, r.d, d_du, d_dv) : 0.0;
      // A pixel many cells wide meets the ground averaged to half its own scale (a pyramid
      // level): the hit moves by a small fraction of a pixel, and the samples stay in cache
      // instead of striding across the full-resolution grid.
      r.surface_level = 0;
      if (pyramid) {
        const double cells = r.t0 * r.footprint_per_depth * inv_res;
        if (cells >= 4.0) {
          r.surface_level = std::min(pyramid->max_level(), static_cast<int>(std::log2(cells)) - 1);
          if (r.surface_level < pyramid->first_level()) r.surface_level = 0;
        }
      }
      r.g0 = gap(r, r.t0);
      r.t = r.t0;
      r.first_guess = std::abs(r.g0) < tolerance_m;
      r.converged = r.first_guess;
      if (!r.converged) {
        r.t1 = r.t0 - r.g0 / r.d.z();  // fixed-point step: onto the plane at the sampled height
        r.g1 = gap(r, r.t1);
        r.searching = true;
      }
    }
    for (int step = 0; step < 4; ++step) {
      for (int i = 0; i < n; ++i) {
        PixelRay& r = rays[i];
        if (!r.searching) continue;
        if (std::abs(r.g1) < tolerance_m) {
          r.converged = true;
          r.t = r.t1;
          r.searching = false;
          continue;
        }
        const double slope = (r.g1 - r.g0) / (r.t1 - r.t0);
        // Near-grazing rays (ground rising nearly as fast as the ray falls) may hit an earlier
        // ridge than the root the secant finds; leave those to the exact march.
        if (!(slope < 0.25 * r.d.z()) || !std::isfinite(slope)) {
          r.searching = false;
          continue;
        }
        r.t0 = r.t1;
        r.g0 = r.g1;
        r.t1 = r.t1 - r.g1 / slope;
        r.g1 = gap(r, r.t1);
      }
    }
    for (int i = 0; i < n; ++i) {
      PixelRay& r = rays[i];
      if (!r.cast) continue;
      if (r.converged && !r.first_guess && r.t <= 0.0) r.converged = false;
      if (r.converged) {
        r.point = origin + r.t * r.d;
      } else {
        const auto exact = terrain.IntersectRay(origin, r.d);
        if (!exact) continue;
        r.point = *exact;
        r.t = (r.point.z() - origin.z()) / r.d.z();
      }
      r.hit = r.point.x() >= west && r.point.x() <= east && r.point.y() >= south &&
              r.point.y() <= north;
    }
  };

  // The channels of a hit pixel before noise.
  auto shade_pixel = [&](const PixelRay& r, double* value) {
    const Eigen::Vector3d& hit = r.point;
    const double footprint_m = r.t * r.footprint_per_depth;
    const double x = (hit.x() - west) * inv_res;
    const double y = (north - hit.y()) * inv_res;
    float albedo[3] = {0.0F, 0.0F, 0.0F};
    const double lod = footprint_m > res ? std::log2(footprint_m * inv_res) : 0.0;
    // Albedo and slope at the pixel's own scale (blended between the two pyramid levels around
    // it), so relief and texture finer than a pixel average out instead of aliasing; at full
    // resolution the slope is a central difference as wide as the footprint.
    Eigen::Vector2d slope;
    if (lod <= 0.0 || !pyramid) {
      surface.SampleAlbedoAndSlope(x, y, albedo, &slope);
    } else {
      // Finer than the pyramid's first level only the base grid itself is left to blend with.
      const double finest = pyramid->first_level() == 1 ? 0.0 : pyramid->first_level();
      const double clamped = std::clamp(lod, finest, static_cast<double>(pyramid->max_level()));
      const int level = std::min(static_cast<int>(clamped), pyramid->max_level() - 1);
      const auto blend = static_cast<float>(clamped - level);
      float fine[3], coarse[3];
      Eigen::Vector2d fine_slope, coarse_slope;
      if (level == 0) {
        // Wider than a cell, the slope takes differences as wide as the footprint.
        SampleBaseAlbedo(terrain, x, y, fine);
        fine_slope = BaseSlope(elevation, hit, footprint_m);
      } else {
        pyramid->SampleAlbedoAndSlope(level, x, y, fine, &fine_slope);
      }
      pyramid->SampleAlbedoAndSlope(level + 1, x, y, coarse, &coarse_slope);
      for (int b = 0; b < bands; ++b) albedo[b] = fine[b] + blend * (coarse[b] - fine[b]);
      slope = fine_slope + blend * (coarse_slope - fine_slope);
    }
    const double gx = slope.x();
    const double gy = slope.y();
    const double lambert = std::max(
        0.0, (-gx * sun.x() - gy * sun.y() + sun.z()) / std::sqrt(gx * gx + gy * gy + 1.0));
    const double shade = 255.0 * (kAmbient + diffuse * lambert) * shade_norm;
    if (camera.channels == 3) {
      for (int c = 0; c < 3; ++c) value[c] = shade * albedo[bands == 3 ? c : 0];
    } else {
      // OpenCV's BGR-to-grey weights, so perception sees what cv::cvtColor would give it.
      const double grey =
          bands == 3 ? 0.114 * albedo[0] + 0.587 * albedo[1] + 0.299 * albedo[2] : albedo[0];
      value[0] = shade * grey;
    }
  };

  // Rows go a block at a time: cast and shaded in lock-step into `values`, then noise is added in
  // raster order, the order the deviates are drawn in. Without a pyramid a lane kernel casts and
  // shades the block's rows past their first pixels, one row per lane.
  render_internal::LaneFrame lanes;
  const bool use_lanes = kernel != RenderKernel::kScalar && !pyramid && surface.Describe(&lanes);
  const int rows_in_flight = use_lanes ? render_internal::RowsInFlight(kernel) : kRowsInFlight;
  if (use_lanes) {
    lanes.width = width;
    for (int i = 0; i < 3; ++i) {
      lanes.origin[i] = origin[i];
      lanes.d0[i] = d0[i];
      lanes.d_du[i] = d_du[i];
      lanes.d_dv[i] = d_dv[i];
      lanes.sun[i] = sun[i];
    }
    lanes.west = west;
    lanes.north = north;
    lanes.east = east;
    lanes.south = south;
    lanes.inv_res = inv_res;
    lanes.tolerance_m = tolerance_m;
    lanes.bands = bands;
    lanes.channels = camera.channels;
    lanes.ambient = kAmbient;
    lanes.diffuse = diffuse;
    lanes.shade_norm = shade_norm;
    lanes.terrain = &terrain;
  }
  const int channels = camera.channels;
  std::vector<double> values(static_cast<std::size_t>(rows_in_flight) * width * channels);
  std::vector<std::uint8_t> hits(static_cast<std::size_t>(rows_in_flight) * width);
  std::array<PixelRay, kMaxRowsInFlight> rays;
  auto keep = [&](int lane, int u, double* guess_z) {
    const PixelRay& r = rays[lane];
    const std::size_t index = static_cast<std::size_t>(lane) * width + u;
    hits[index] = r.hit ? 1 : 0;
    if (!r.hit) return;
    guess_z[lane] = r.point.z();
    shade_pixel(r, &values[index * channels]);
  };
  double row_guess_z = plane_z;
  for (int v0 = 0; v0 < height; v0 += rows_in_flight) {
    const int n = std::min(rows_in_flight, height - v0);
    std::array<double, kMaxRowsInFlight> guess_z;
    // A row's first pixel starts from the first hit of the row above, so these go one by one.
    for (int i = 0; i < n; ++i) {
      guess_z[i] = row_guess_z;
      cast(0, v0 + i, 1, &guess_z[i], &rays[i]);
      keep(i, 0, guess_z.data());
      if (rays[i].hit) row_guess_z = guess_z[i];
    }
    if (use_lanes && n == rows_in_flight) {
      render_internal::CastAndShadeRows(kernel, lanes, v0, guess_z.data(), values.data(),
                                        hits.data());
    } else {
      for (int u = 1; u < width; ++u) {
        cast(u, v0, n, guess_z.data(), rays.data());
        for (int i = 0; i < n; ++i) keep(i, u, guess_z.data());
      }
    }
    for (int i = 0; i < n; ++i) {
      const std::uint8_t* row_hits = &hits[static_cast<std::size_t>(i) * width];
      for (int u = 0; u < width;) {
        if (!row_hits[u]) {
          ++u;
          continue;
        }
        int end = u + 1;
        while (end < width && row_hits[end]) ++end;
        // A run of pixels that hit: their channels lie side by side, and so do their deviates.
        const double* value = &values[(static_cast<std::size_t>(i) * width + u) * channels];
        std::uint8_t* out =
            &image.pixels[(static_cast<std::size_t>(v0 + i) * width + u) * channels];
        for (int count = (end - u) * channels; count > 0;) {
          int taken = count;
          const double* deviates = add_noise ? gauss->Take(count, &taken) : nullptr;
          render_internal::QuantiseLevels(kernel, value, deviates, camera.noise_stddev, taken, out);
          value += taken;
          out += taken;
          count -= taken;
        }
        u = end;
      }
    }
  }
  return image;
}

RenderKernel FastestKernel() {
  static const RenderKernel kernel = render_internal::AvailableRenderKernels().front();
  return kernel;
}

}  // namespace

struct TerrainRenderer::Impl {
  explicit Impl(const Terrain& t) : terrain(t), surface(t) {}
  const Terrain& terrain;
  SurfaceCells surface;
};

TerrainRenderer::TerrainRenderer(const Terrain& terrain) : impl_(std::make_unique<Impl>(terrain)) {}
TerrainRenderer::~TerrainRenderer() = default;
TerrainRenderer::TerrainRenderer(TerrainRenderer&&) noexcept = default;

Image TerrainRenderer::Render(const CameraModel& camera, const Pose& vehicle_pose, Rng* noise) {
  return RenderFrame(impl_->terrain, impl_->surface, camera, vehicle_pose, noise, FastestKernel());
}

Image RenderView(const Terrain& terrain, const CameraModel& camera, const Pose& vehicle_pose,
                 Rng* noise) {
  return TerrainRenderer(terrain).Render(camera, vehicle_pose, noise);
}

Image render_internal::RenderViewWithKernel(const Terrain& terrain, const CameraModel& camera,
                                            const Pose& vehicle_pose, Rng* noise,
                                            RenderKernel kernel) {
  SurfaceCells surface(terrain);
  return RenderFrame(terrain, surface, camera, vehicle_pose, noise, kernel);
}

}  // namespace aeroasis
