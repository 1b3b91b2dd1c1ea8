#include "aeroasis/sim/terrain.hpp"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cmath>
#include <limits>

#include "terrain_generator.hpp"

namespace aeroasis {

std::string_view TerrainUnitName(TerrainUnit unit) {
  switch (unit) {
    case TerrainUnit::kPlains:
      return "plains";
    case TerrainUnit::kLake:
      return "lake";
    case TerrainUnit::kDunes:
      return "dunes";
    case TerrainUnit::kChannel:
      return "channel";
    case TerrainUnit::kCryovolcanicFlow:
      return "cryovolcanic_flow";
    case TerrainUnit::kCrater:
      return "crater";
  }
  assert(false && "unknown TerrainUnit");
  return "unknown";
}

Terrain::Terrain(const LocalFrame& frame, double west_m, double north_m, double resolution_m,
                 int cols, int rows, int bands)
    : frame_(frame),
      west_m_(west_m),
      north_m_(north_m),
      resolution_m_(resolution_m),
      cols_(cols),
      rows_(rows),
      bands_(bands) {
  assert(cols > 0 && rows > 0);
  assert(bands == 1 || bands == 3);
  assert(resolution_m > 0.0 && std::isfinite(resolution_m));
  const std::size_t cells = static_cast<std::size_t>(cols) * static_cast<std::size_t>(rows);
  elevation_.assign(cells, 0.0F);
  albedo_.assign(cells * static_cast<std::size_t>(bands), 0.0F);
  units_.assign(cells, TerrainUnit::kPlains);
}

bool Terrain::Contains(double east_m, double north_m) const {
  return east_m >= west_m_ && east_m <= this->east_m() && north_m <= north_m_ &&
         north_m >= south_m();
}

namespace {

// Bilinear weights of a point between cell centres, clamped to the border cells.
struct BilinearTaps {
  int c0, c1, r0, r1;
  double fc, fr;
};

BilinearTaps TapsAt(double east_m, double north_m, double west_m, double north_edge_m,
                    double resolution_m, int cols, int rows) {
  double x = (east_m - west_m) / resolution_m - 0.5;
  double y = (north_edge_m - north_m) / resolution_m - 0.5;
  x = std::clamp(x, 0.0, static_cast<double>(cols - 1));
  y = std::clamp(y, 0.0, static_cast<double>(rows - 1));
  BilinearTaps taps;
  taps.c0 = static_cast<int>(x);
  taps.r0 = static_cast<int>(y);
  taps.c1 = std::min(taps.c0 + 1, cols - 1);
  taps.r1 = std::min(taps.r0 + 1, rows - 1);
  taps.fc = x - taps.c0;
  taps.fr = y - taps.r0;
  return taps;
}

}  // namespace

double Terrain::ElevationAt(double east_m, double north_m) const {
  const BilinearTaps t = TapsAt(east_m, north_m, west_m_, north_m_, resolution_m_, cols_, rows_);
  const double top = elevation(t.c0, t.r0) + t.fc * (elevation(t.c1, t.r0) - elevation(t.c0, t.r0));
  const double bottom =
      elevation(t.c0, t.r1) + t.fc * (elevation(t.c1, t.r1) - elevation(t.c0, t.r1));
  return top + t.fr * (bottom - top);
}

double Terrain::AlbedoAt(double east_m, double north_m, int band) const {
  assert(band >= 0 && band < bands_);
  const BilinearTaps t = TapsAt(east_m, north_m, west_m_, north_m_, resolution_m_, cols_, rows_);
  const double a00 = albedo(t.c0, t.r0, band);
  const double a10 = albedo(t.c1, t.r0, band);
  const double a01 = albedo(t.c0, t.r1, band);
  const double a11 = albedo(t.c1, t.r1, band);
  const double top = a00 + t.fc * (a10 - a00);
  const double bottom = a01 + t.fc * (a11 - a01);
  return top + t.fr * (bottom - top);
}

TerrainUnit Terrain::UnitAt(double east_m, double north_m) const {
  const double x = std::floor((east_m - west_m_) / resolution_m_);
  const double y = std::floor((north_m_ - north_m) / resolution_m_);
  const int col = static_cast<int>(std::clamp(x, 0.0, static_cast<double>(cols_ - 1)));
  const int row = static_cast<int>(std::clamp(y, 0.0, static_cast<double>(rows_ - 1)));
  return unit(col, row);
}

Eigen::Vector2d Terrain::CellCentre(int col, int row) const {
  return {west_m_ + (col + 0.5) * resolution_m_, north_m_ - (row + 0.5) * resolution_m_};
}

void Terrain::UpdateElevationBounds() const {
  // Concurrent const callers may all find the cache cold; each then stores the same values through
  // atomic_ref, so there is no data race, and the release store publishes the bounds.
  std::atomic_ref<bool> valid(elevation_bounds_valid_);
  if (valid.load(std::memory_order_acquire)) return;
  float lo = std::numeric_limits<float>::infinity();
  float hi = -std::numeric_limits<float>::infinity();
  for (const float z : elevation_) {
    lo = std::min(lo, z);
    hi = std::max(hi, z);
  }
  std::atomic_ref<float>(min_elevation_m_).store(lo, std::memory_order_relaxed);
  std::atomic_ref<float>(max_elevation_m_).store(hi, std::memory_order_relaxed);
  valid.store(true, std::memory_order_release);
}

double Terrain::MinElevationM() const {
  UpdateElevationBounds();
  return std::atomic_ref<float>(min_elevation_m_).load(std::memory_order_relaxed);
}

double Terrain::MaxElevationM() const {
  UpdateElevationBounds();
  return std::atomic_ref<float>(max_elevation_m_).load(std::memory_order_relaxed);
}

std::optional<Eigen::Vector3d> Terrain::IntersectRay(const Eigen::Vector3d& origin_enu_m,
                                                     const Eigen::Vector3d& direction_enu) const {
  const double length = direction_enu.norm();
  if (!(length > 0.0) || !origin_enu_m.allFinite()) return std::nullopt;
  const Eigen::Vector3d d = direction_enu / length;
  // A horizontal or rising ray could only hit a wall beside it; the map has none it can be asked
  // about, so both count as a miss.
  if (d.z() > -1e-9) return std::nullopt;

  const double z_min = MinElevationM();
  const double z_max = MaxElevationM();

  // The part of the ray inside the map's horizontal extent (slab test on east and north).
  double t_in = 0.0;
  double t_out = std::numeric_limits<double>::infinity();
  const double lo[2] = {west_m_, south_m()};
  const double hi[2] = {east_m(), north_m_};
  for (int axis = 0; axis < 2; ++axis) {
    const double o = origin_enu_m[axis];
    const double v = d[axis];
    if (std::abs(v) < 1e-15) {
      if (o < lo[axis] || o > hi[axis]) return std::nullopt;
      continue;
    }
    double t0 = (lo[axis] - o) / v;
    double t1 = (hi[axis] - o) / v;
    if (t0 > t1) std::swap(t0, t1);
    t_in = std::max(t_in, t0);
    t_out = std::min(t_out, t1);
  }
  if (t_in > t_out) return std::nullopt;

  // Above the highest cell nothing can be hit, below the lowest the ray must already have hit:
  // jump straight to the first plane (a 6 km high camera then marches only through the relief).
  const double t_top = std::max(0.0, (origin_enu_m.z() - z_max) / -d.z());
  const double t_bottom = (origin_enu_m.z() - (z_min - 1e-3)) / -d.z();
  const double t_start = std::max(t_in, t_top);
  const double t_stop = std::min(t_out, t_bottom);
  if (t_start > t_stop) return std::nullopt;

  auto height_above = [&](double t) {
    const Eigen::Vector3d p = origin_enu_m + t * d;
    return p.z() - ElevationAt(p.x(), p.y());
  };

  double t_prev = t_start;
  double f_prev = height_above(t_start);
  if (f_prev <= 0.0) {
    // Starting on the top plane means touching the highest cell; starting lower means the ray
    // begins underground or enters the map through its side below the surface.
    const bool started_on_top_plane = t_top > 0.0 && t_top >= t_in;
    if (started_on_top_plane) return origin_enu_m + t_start * d;
    if (f_prev > -1e-6) return origin_enu_m + t_start * d;
    return std::nullopt;
  }

  // Half-cell horizontal steps so no cell is skipped; a near-vertical ray crosses the relief in
  // one or two steps and is resolved by the bisection.
  const double horizontal = std::hypot(d.x(), d.y());
  const double step = horizontal > 1e-12 ? 0.5 * resolution_m_ / horizontal : t_stop - t_start;
  while (t_prev < t_stop) {
    const double t = std::min(t_prev + std::max(step, 1e-9), t_stop);
    const double f = height_above(t);
    if (f <= 0.0) {
      double a = t_prev, fa = f_prev, b = t, fb = f;
      for (int i = 0; i < 50 && b - a > 1e-5; ++i) {
        const double mid = 0.5 * (a + b);
        const double fm = height_above(mid);
        if (fm > 0.0) {
          a = mid;
          fa = fm;
        } else {
          b = mid;
          fb = fm;
        }
      }
      // Linear interpolation inside the last bracket is exact for a locally planar surface.
      const double t_hit = fa - fb > 0.0 ? a + (b - a) * fa / (fa - fb) : b;
      return origin_enu_m + t_hit * d;
    }
    t_prev = t;
    f_prev = f;
  }
  return std::nullopt;
}

Result<Terrain> MakeTerrain(const TerrainSpec& spec, const LocalFrame& frame,
                            const std::string& source_name) {
  switch (spec.source) {
    case TerrainSpec::Source::kGenerated:
      return GenerateTerrain(spec, frame, source_name);
    case TerrainSpec::Source::kOrthophoto:
      return LoadOrthophotoTerrain(spec, frame, source_name);
  }
  return Fail(source_name + ": terrain.source: unknown terrain source");
}

}  // namespace aeroasis
