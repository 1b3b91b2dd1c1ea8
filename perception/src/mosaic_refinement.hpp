#pragma once
// Global refinement of the mosaic's frame poses and the exposure gains (internal to mosaic.cpp).
#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/perception/frame_pose.hpp"
#include "aeroasis/perception/mosaic.hpp"

namespace aeroasis::mosaic_internal {

// A registered pair: pixel correspondences (full resolution) of frames a and b.
struct PairConstraint {
  std::size_t a = 0;
  std::size_t b = 0;
  bool consecutive = true;
  std::vector<Eigen::Vector2d> points_a;
  std::vector<Eigen::Vector2d> points_b;
};

struct RefinementResult {
  std::vector<FramePose> poses;  // refined (the priors where the solve failed)
  std::string termination;       // converged, budget, failed, not-run
  std::string message;
  int iterations = 0;
  double rms_before_m = 0;  // RMS ground distance of the correspondences
  double rms_after_m = 0;
};

// The camera position (east, north, height above ground) and rotation of each frame, fitted with
// Ceres to the pairs' correspondences under the priors of the given poses.
RefinementResult RefinePoses(const std::vector<FramePose>& priors,
                             const std::vector<PairConstraint>& pairs,
                             const MosaicOptions& options);

// RMS distance between the ground points of each pair's correspondences under `poses`.
double PairRmsM(const std::vector<FramePose>& poses, const std::vector<PairConstraint>& pairs);

// Heading, pitch and roll of a camera rotation (inverse of FramePose::RotationEnuFromCamera for
// the pose's mount); writes them into *pose.
void SetRotationEnuFromCamera(const Eigen::Matrix3d& enu_from_camera, FramePose* pose);

// Mean grey level of a frame in a grid of blocks (kGainBlocksX x kGainBlocksY, row-major).
constexpr int kGainBlocksX = 8;
constexpr int kGainBlocksY = 6;
using BlockMeans = std::vector<float>;

// A camera's radial fall-off: brightness at normalised radius r (0 at the image centre, 1 at the
// corners) is v(r) = 1 + c2 r^2 + c4 r^4 times the centre's.
struct RadialVignetting {
  double c2 = 0;
  double c4 = 0;
  double At(double r) const { return AtRadiusSquared(r * r); }
  double AtRadiusSquared(double r2) const { return 1 + c2 * r2 + c4 * r2 * r2; }
};

// The fall-off common to all frames of one camera, from their block means: each frame's blocks
// over its own mean, the median over the frames per block, a least-squares fit of v(r). Scene
// content averages out over a flight, the camera's fall-off does not. nullopt with fewer than
// min_frames frames.
std::optional<RadialVignetting> FitVignetting(const std::vector<BlockMeans>& blocks,
                                              int min_frames = 8);

// Per-frame gains (multiplying each frame's values) that make the overlaps agree, with a prior
// pulling each towards 1; clamped to [0.5, 2].
std::vector<double> FitGains(const std::vector<FramePose>& poses,
                             const std::vector<BlockMeans>& blocks,
                             const std::vector<PairConstraint>& pairs);

}  // namespace aeroasis::mosaic_internal
