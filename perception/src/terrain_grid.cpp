// The elevation grid of terrain_reconstruction.hpp: median height per cell, slope from the
// grid's gradient, roughness about each cell's own plane.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/statistics.hpp"
#include "aeroasis/perception/terrain_reconstruction.hpp"

namespace aeroasis {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Cells of `resolution` holding at least one point, and the mean count in them.
double MeanPointsPerOccupiedCell(const std::vector<Eigen::Vector3d>& points, double resolution) {
  std::unordered_map<std::int64_t, int> counts;
  for (const auto& p : points) {
    const auto c = static_cast<std::int64_t>(std::floor(p.x() / resolution));
    const auto r = static_cast<std::int64_t>(std::floor(p.y() / resolution));
    ++counts[(c << 32) ^ (r & 0xffffffff)];
  }
  return counts.empty() ? 0.0 : static_cast<double>(points.size()) / counts.size();
}

}  // namespace

Eigen::Vector2d ElevationGrid::CellCentre(int col, int row) const {
  return {west_m + (col + 0.5) * resolution_m, north_m - (row + 0.5) * resolution_m};
}

std::optional<std::pair<int, int>> ElevationGrid::CellOf(double east, double north) const {
  const int col = static_cast<int>(std::floor((east - west_m) / resolution_m));
  const int row = static_cast<int>(std::floor((north_m - north) / resolution_m));
  if (col < 0 || row < 0 || col >= cols || row >= rows) return std::nullopt;
  return std::pair{col, row};
}

std::optional<double> ElevationGrid::ElevationAt(double east, double north) const {
  const auto cell = CellOf(east, north);
  if (!cell) return std::nullopt;
  const float z = elevation_m[Index(cell->first, cell->second)];
  if (std::isnan(z)) return std::nullopt;
  return z;
}

int ElevationGrid::filled_cells() const {
  return static_cast<int>(std::count_if(elevation_m.begin(), elevation_m.end(),
                                        [](float z) { return !std::isnan(z); }));
}

ElevationGrid BuildElevationGrid(const std::vector<Eigen::Vector3d>& points, double resolution_m,
                                 int min_points_per_cell) {
  ElevationGrid g;
  if (points.empty()) return g;
  min_points_per_cell = std::max(min_points_per_cell, 1);
  Eigen::Vector2d lo = points.front().head<2>(), hi = lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  if (!(resolution_m > 0)) {
    // About four points a cell where there are points: a first guess from the bounding box,
    // corrected once by the occupancy it gives (a survey's lines leave much of the box empty).
    constexpr double kPointsPerCell = 4.0;
    const double area = std::max((hi - lo).prod(), 1e-6);
    double r = std::sqrt(area * kPointsPerCell / static_cast<double>(points.size()));
    r = std::clamp(r, 0.05, 100.0);
    const double mean = MeanPointsPerOccupiedCell(points, r);
    if (mean > 0) r *= std::sqrt(kPointsPerCell / mean);
    resolution_m = std::clamp(r, 0.05, 100.0);
  }
  g.resolution_m = resolution_m;
  g.west_m = std::floor(lo.x() / resolution_m) * resolution_m;
  g.north_m = (std::floor(hi.y() / resolution_m) + 1) * resolution_m;
  g.cols = static_cast<int>(std::floor((hi.x() - g.west_m) / resolution_m)) + 1;
  g.rows = static_cast<int>(std::floor((g.north_m - lo.y()) / resolution_m)) + 1;
  const std::size_t cells = static_cast<std::size_t>(g.cols) * static_cast<std::size_t>(g.rows);
  std::vector<std::vector<int>> members(cells);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (const auto cell = g.CellOf(points[i].x(), points[i].y())) {
      members[g.Index(cell->first, cell->second)].push_back(static_cast<int>(i));
    }
  }
  g.elevation_m.assign(cells, kNaN);
  g.slope_deg.assign(cells, kNaN);
  g.roughness_m.assign(cells, kNaN);
  g.points.assign(cells, 0);
  std::vector<double> z;
  for (std::size_t c = 0; c < cells; ++c) {
    const auto& m = members[c];
    g.points[c] = static_cast<int>(m.size());
    if (static_cast<int>(m.size()) < min_points_per_cell) continue;
    z.clear();
    for (int i : m) z.push_back(points[static_cast<std::size_t>(i)].z());
    g.elevation_m[c] = static_cast<float>(MedianInPlace(z));
    if (m.size() >= 3) {
      // z = a + b east + c north through the cell's points; the RMS residual is the roughness.
      Eigen::MatrixXd a(static_cast<Eigen::Index>(m.size()), 3);
      Eigen::VectorXd b(static_cast<Eigen::Index>(m.size()));
      const Eigen::Vector3d origin = points[static_cast<std::size_t>(m.front())];
      for (std::size_t k = 0; k < m.size(); ++k) {
        const Eigen::Vector3d p = points[static_cast<std::size_t>(m[k])] - origin;
        a.row(static_cast<Eigen::Index>(k)) << 1.0, p.x(), p.y();
        b[static_cast<Eigen::Index>(k)] = p.z();
      }
      const Eigen::Vector3d fit = a.colPivHouseholderQr().solve(b);
      g.roughness_m[c] = static_cast<float>(
          std::sqrt((a * fit - b).squaredNorm() / static_cast<double>(m.size())));
    }
  }
  // Slope from the grid's gradient: central differences where both neighbours are filled,
  // one-sided where only one is.
  const auto at = [&](int col, int row) -> float {
    if (col < 0 || row < 0 || col >= g.cols || row >= g.rows) return kNaN;
    return g.elevation_m[g.Index(col, row)];
  };
  const auto derivative = [&](float minus, float centre, float plus) -> double {
    if (!std::isnan(minus) && !std::isnan(plus)) return (plus - minus) / (2 * resolution_m);
    if (!std::isnan(plus)) return (plus - centre) / resolution_m;
    if (!std::isnan(minus)) return (centre - minus) / resolution_m;
    return std::numeric_limits<double>::quiet_NaN();
  };
  for (int row = 0; row < g.rows; ++row) {
    for (int col = 0; col < g.cols; ++col) {
      const float z0 = at(col, row);
      if (std::isnan(z0)) continue;
      const double dx = derivative(at(col - 1, row), z0, at(col + 1, row));
      const double dy = derivative(at(col, row + 1), z0, at(col, row - 1));  // rows run south
      if (std::isnan(dx) || std::isnan(dy)) continue;
      g.slope_deg[g.Index(col, row)] = static_cast<float>(RadToDeg(std::atan(std::hypot(dx, dy))));
    }
  }
  return g;
}

}  // namespace aeroasis
