#pragma once
// Terrain structure from motion: a point cloud of the ground and what stands on it,
// and a gridded elevation map with slope and roughness, from the navigation frames and their
// estimated motion.
//
// Corners are TRACKED from frame to frame (pyramidal Lucas-Kanade on a contrast-equalised copy,
// started where the ground plane puts each corner -- the navigator's homography, or the one the
// two poses imply -- so that rotations and long baselines are followed; a forward-backward check
// drops what does not track both ways; a new corner is refined to the sub-pixel once it has
// tracked) and checked against the epipolar geometry of the pair (an essential-matrix RANSAC, not
// a homography: points off the ground plane -- trees, buildings -- are what structure is made of;
// it searches no longer than finding min_pair_inliers inliers takes). When tracks end they are
// triangulated with the frames' camera poses (frame_pose.hpp: the estimated motion) and refined by
// a bundle adjustment (Ceres: points, camera positions and rotations -- quaternions on
// EigenQuaternionManifold -- with the pose estimates as priors, the altimeter's height over the
// points below each camera, and a robust loss on the reprojection errors). Points must be seen with
// enough parallax, reproject within a few pixels, and lie in front of and below their cameras;
// a PCL statistical outlier filter then removes isolated points. The elevation grid takes the
// median height of the points per cell; slope comes from the grid's gradient, roughness is the
// RMS of the points about their cell's plane.
//
// Elevations are ENU up in the mission frame (the same datum as sim/terrain.hpp's
// ElevationAt), so they inherit the error of the cameras' altitude; the summary also gives the
// points' height above the ground the altimeter saw (camera altitude minus height above ground).
//
// Memory: the previous frame (shrunk, grey, with its KLT pyramid) and its corners, the tracks still
// open, and the observations of finished tracks up to max_pending_observations (beyond, they are
// triangulated with the poses known then, and dropped); the cloud is thinned evenly beyond
// max_points. PCL stays out of this header.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/frame_pose.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

struct TerrainOptions {
  // --- Tracking ---------------------------------------------------------------------------------
  // Frames are shrunk to this (longer side) first. At half a 1000x750 frame the clouds of the
  // real flights keep their point counts and elevations at a fraction of the cost
  // (bench/RESULTS.md).
  int max_side_px = 500;
  int max_corners = 2500;          // corners tracked at once (new ones fill the gaps)
  int min_corner_distance_px = 4;  // between corners, pixels of the shrunk frame
  double corner_quality = 0.005;   // Shi-Tomasi, relative to the strongest corner
  double clahe_clip_limit = 2.0;   // 0: none
  // OpenCV's Lucas-Kanade runs along each row of the window eight pixels at a time and the rest
  // one by one: a 16-pixel window costs about half a 15-pixel one, for the same corners tracked
  // (bench/RESULTS.md).
  int klt_window_px = 16;
  // Pyramid levels: each doubles how far from its predicted place a corner can be found -- a
  // tree top moves further than the ground the prediction is for (3 levels of the half-size
  // frame reach as far as 4 of the full one).
  int klt_levels = 3;
  // Lucas-Kanade iterations per level: a corner that tracks converges in a few; most of the
  // cost is the corners that do not (faint fields), which use them all.
  int klt_max_iterations = 10;
  double max_forward_backward_px = 1.0;
  double epipolar_threshold_px = 1.0;  // essential-matrix RANSAC, pixels of the shrunk frame
  int min_pair_inliers = 20;           // fewer: the pair adds no observations
  // --- Triangulation
  // ------------------------------------------------------------------------------
  double min_parallax_deg = 3.0;     // widest angle between a point's rays
  double max_reprojection_px = 2.0;  // RMS over its observations, full-resolution pixels
  // --- Bundle adjustment ------------------------------------------------------------------------
  bool bundle_adjust = true;
  // The altimeter in the adjustment: each camera's height above the ground is the height of the
  // camera over the points it sees straight below it (robust, so that trees may stand there).
  bool use_altimeter = true;
  double pixel_sigma_px = 1.0;
  double huber_px = 1.5;
  int max_bundle_points = 4000;  // points in the adjustment (the rest follow the refined poses)
  int max_iterations = 50;
  // A wall-clock limit, unset by default: one read off the host's clock would make the result
  // depend on the machine's load (see SmootherOptions).
  std::optional<double> max_solver_time_s;
  // --- Outliers and memory ----------------------------------------------------------------------
  int outlier_neighbours = 16;  // PCL StatisticalOutlierRemoval mean-k
  double outlier_stddev = 2.0;  // and its standard-deviation multiplier
  std::size_t max_pending_observations = 2'000'000;
  std::size_t max_points = 2'000'000;
  // --- Elevation grid ---------------------------------------------------------------------------
  double grid_resolution_m = 0;  // 0: from the point density (about 4 points a cell)
  int min_points_per_cell = 2;

  static const ParameterTable<TerrainOptions>& Parameters();
  Status Validate(std::string_view source = "terrain") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// A north-up grid in the mission's ENU frame: cell (col, row) has its centre at
// east = west_m + (col + 0.5) * resolution_m, north = north_m - (row + 0.5) * resolution_m.
// Cells without enough points are NaN in every layer.
struct ElevationGrid {
  double west_m = 0;
  double north_m = 0;
  double resolution_m = 1;
  int cols = 0;
  int rows = 0;
  std::vector<float> elevation_m;  // median ENU up of the cell's points
  std::vector<float> slope_deg;    // from the elevation gradient (central differences)
  std::vector<float> roughness_m;  // RMS of the cell's points about their least-squares plane
  std::vector<int> points;         // points per cell

  std::size_t Index(int col, int row) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(cols) +
           static_cast<std::size_t>(col);
  }
  Eigen::Vector2d CellCentre(int col, int row) const;
  // The cell containing a point, if any.
  std::optional<std::pair<int, int>> CellOf(double east_m, double north_m) const;
  std::optional<double> ElevationAt(double east_m, double north_m) const;  // nearest cell
  int filled_cells() const;
};

// Builds the grid from points (ENU metres). resolution_m 0: chosen from the density.
ElevationGrid BuildElevationGrid(const std::vector<Eigen::Vector3d>& points_enu_m,
                                 double resolution_m, int min_points_per_cell);

// Which points survive PCL's statistical outlier removal (mean distance to the k nearest
// neighbours within mean + stddev_mult * sigma of all points').
std::vector<bool> StatisticalInliers(const std::vector<Eigen::Vector3d>& points, int neighbours,
                                     double stddev_mult);

struct TerrainFrameReport {
  std::size_t index = 0;
  int corners = 0;           // tracked from the previous frame
  int tracked = 0;           // found in this frame, both ways
  int epipolar_inliers = 0;  // of those, consistent with the essential matrix: observations
  int new_corners = 0;       // detected in this frame, to be tracked into the next
  int tracks_continued = 0;
  int tracks_open = 0;
  double ms = 0;
};

struct TerrainSummary {
  int frames = 0;
  long long tracks = 0;  // finished tracks with two or more observations
  long long points_triangulated = 0;
  long long rejected_parallax = 0;
  long long rejected_reprojection = 0;
  long long rejected_geometry = 0;  // behind or above a camera
  long long outliers_removed = 0;   // by the statistical filter
  long long points = 0;             // in the final cloud
  // Bundle adjustment.
  bool bundle_adjusted = false;
  std::string bundle_termination;
  int bundle_iterations = 0;
  double reprojection_rms_before_px = 0;
  double reprojection_rms_after_px = 0;
  double mean_camera_move_m = 0;
  // The grid.
  double grid_resolution_m = 0;
  int grid_cols = 0;
  int grid_rows = 0;
  int grid_filled_cells = 0;
  double elevation_min_m = 0;  // over filled cells
  double elevation_p5_m = 0;
  double elevation_median_m = 0;
  double elevation_p95_m = 0;
  double elevation_max_m = 0;
  double slope_median_deg = 0;
  double roughness_median_m = 0;
  // Point heights above the ground the altimeter saw under the cameras (camera altitude minus
  // height above ground, the median over frames): p5, median, p95.
  double height_above_altimeter_ground_p5_m = 0;
  double height_above_altimeter_ground_median_m = 0;
  double height_above_altimeter_ground_p95_m = 0;
  double cpu_ms = 0;
};

std::string TerrainSummaryJson(const TerrainSummary& summary);

class TerrainReconstructor {
 public:
  static Result<TerrainReconstructor> Create(const LocalFrame& frame, TerrainOptions options);
  ~TerrainReconstructor();
  TerrainReconstructor(TerrainReconstructor&&) noexcept;
  TerrainReconstructor& operator=(TerrainReconstructor&&) noexcept;

  const TerrainOptions& options() const;
  // Adds a frame at its pose estimate and tracks the previous frame's corners into it.
  // `homography_from_previous`: maps full-resolution pixels of the previous frame to this one
  // (the navigator's registration), where the tracking starts; nullptr: the one the two poses
  // imply for the ground plane. Errors: an unusable image or pose, naming the frame (the frame is
  // not added).
  Result<TerrainFrameReport> AddFrame(const Image& image, const FramePose& pose,
                                      const Eigen::Matrix3d* homography_from_previous = nullptr);
  std::size_t frame_count() const;
  // Replaces the pose estimate of frame `index` (a smoothed trajectory), for observations not
  // triangulated yet. False for an index never added.
  bool UpdatePose(std::size_t index, const FramePose& pose);

  // Triangulates what is left, bundle-adjusts, filters outliers and grids. Call once.
  Result<TerrainSummary> Finish();
  bool finished() const;

  const ElevationGrid& elevation() const;
  std::vector<Eigen::Vector3d> Points() const;  // the final cloud, ENU metres
  const TerrainSummary& summary() const;

  // Writes <prefix>.ply (binary PLY of the coloured cloud, ENU metres), <prefix>_grid.csv
  // (east_m,north_m,lat_deg,lon_deg,elevation_m,slope_deg,roughness_m,points per filled cell),
  // <prefix>_elevation.png (the grid colour-coded and hill-shaded) and <prefix>.json (the grid's
  // georeference and the summary). Errors name the file.
  Status WriteProducts(const std::string& out_dir, const std::string& prefix = "terrain") const;

 private:
  TerrainReconstructor();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aeroasis
