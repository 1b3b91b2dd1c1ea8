#pragma once
// A georeferenced terrain map: elevation, albedo (1 or 3 bands) and the ground-truth map of terrain
// units, on a north-up grid in the mission's ENU frame. The cameras render from it; tests and the
// mission report use its unit map as the truth that perception and analysis are scored against.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/sim/world_spec.hpp"

namespace aeroasis {

enum class TerrainUnit : std::uint8_t {
  kPlains = 0,
  kLake,
  kDunes,
  kChannel,
  kCryovolcanicFlow,
  kCrater,
};
constexpr int kTerrainUnitCount = 6;
std::string_view TerrainUnitName(TerrainUnit unit);

class Terrain {
 public:
  // A grid of cols x rows cells of resolution_m; cell (col,row) has its centre at
  // east = west_m + (col + 0.5) * resolution_m, north = north_m - (row + 0.5) * resolution_m.
  Terrain(const LocalFrame& frame, double west_m, double north_m, double resolution_m, int cols,
          int rows, int bands);

  const LocalFrame& frame() const { return frame_; }
  double west_m() const { return west_m_; }
  double north_m() const { return north_m_; }
  double east_m() const { return west_m_ + cols_ * resolution_m_; }
  double south_m() const { return north_m_ - rows_ * resolution_m_; }
  double resolution_m() const { return resolution_m_; }
  int cols() const { return cols_; }
  int rows() const { return rows_; }
  int bands() const { return bands_; }
  bool Contains(double east_m, double north_m) const;

  // Bilinear samples; outside the map they clamp to the border. Elevation is the surface's ENU z,
  // metres above the frame origin's tangent plane (so a generated map's plains sit at
  // spec.base_elevation_m - frame.origin().alt_m); the map is small enough to ignore curvature.
  double ElevationAt(double east_m, double north_m) const;
  // Albedo in [0, 1] of one band (band 0 is the only one of a 1-band map; bands are B, G, R).
  double AlbedoAt(double east_m, double north_m, int band) const;
  TerrainUnit UnitAt(double east_m, double north_m) const;  // nearest cell

  // Intersects a ray (origin and direction in ENU metres) with the terrain surface; nullopt when it
  // misses (points upward, or leaves the map before hitting).
  std::optional<Eigen::Vector3d> IntersectRay(const Eigen::Vector3d& origin_enu_m,
                                              const Eigen::Vector3d& direction_enu) const;

  // Lowest and highest cell elevation, which bound ray casts. Cached: the first call after a write
  // through the non-const elevation() rescans every cell of the grid, so read cells through a
  // const Terrain where possible.
  double MinElevationM() const;
  double MaxElevationM() const;

  // Direct cell access (row-major) for generators, loaders and tests.
  float& elevation(int col, int row) {
    elevation_bounds_valid_ = false;
    return elevation_[Index(col, row)];
  }
  float elevation(int col, int row) const { return elevation_[Index(col, row)]; }
  float& albedo(int col, int row, int band) { return albedo_[Index(col, row) * bands_ + band]; }
  float albedo(int col, int row, int band) const {
    return albedo_[Index(col, row) * bands_ + band];
  }
  TerrainUnit& unit(int col, int row) { return units_[Index(col, row)]; }
  TerrainUnit unit(int col, int row) const { return units_[Index(col, row)]; }
  Eigen::Vector2d CellCentre(int col, int row) const;

 private:
  std::size_t Index(int col, int row) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(cols_) +
           static_cast<std::size_t>(col);
  }

  LocalFrame frame_;
  double west_m_, north_m_, resolution_m_;
  int cols_, rows_, bands_;
  std::vector<float> elevation_;
  std::vector<float> albedo_;
  std::vector<TerrainUnit> units_;
  // Elevation bounds cache (see MinElevationM); filled lazily and race-free by concurrent readers.
  void UpdateElevationBounds() const;
  mutable float min_elevation_m_ = 0.0F;
  mutable float max_elevation_m_ = 0.0F;
  mutable bool elevation_bounds_valid_ = false;
};

// Generated (seeded) or loaded from an orthophoto, as the spec says. The map is centred on the
// frame's origin. Errors name the spec's source and field (e.g. an unreadable orthophoto).
Result<Terrain> MakeTerrain(const TerrainSpec& spec, const LocalFrame& frame,
                            const std::string& source_name);

}  // namespace aeroasis
