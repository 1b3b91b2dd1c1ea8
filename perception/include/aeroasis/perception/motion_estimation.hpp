#pragma once
// Image-based motion estimation (IBME): the vehicle's metric ground displacement and
// heading change between two registered down-looking frames.
//
// Each inlier correspondence is a ray from each camera to the same point of the ground plane. The
// estimator works in each frame's LEVEL frame: the body frame with pitch and roll removed (x
// forward along the heading, y left, z up), so no yaw is needed -- the heading CHANGE is one of
// the unknowns. With heights in units of frame a's height above the plane, the unknowns are
//   - the camera tilt (pitch, roll relative to the ground plane) of each frame,
//   - the heading change dpsi (b minus a, clockwise positive like headings),
//   - the displacement d_a of the vehicle in a's level frame,
//   - the height ratio h_b / h_a,
// eight in all, as many as a homography has. They are the maximum-a-posteriori fit (Ceres,
// robust loss) of the pixel reprojection errors of all inliers, with priors on the tilts from the
// vehicle's pitch and roll: when the baseline is long against the height (successive frames of a
// survey), the images fix the tilts better than an autopilot's attitude does (a fixed-wing's
// camera is rarely where the autopilot says it points); when the baseline is short the priors
// hold them. It starts from the closed-form similarity fit of the unit-height ground intercepts
// under the prior tilts. Frame a's height above ground (altimeter, or carried by the height
// ratios) turns d_a into metres. The covariance is the fit's (scaled by its residual spread) plus
// the altimeter's and the ground-plane model's errors.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/image_registration.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

// What is known about the camera when a frame was taken.
struct ViewGeometry {
  CameraIntrinsics intrinsics;
  // Columns: the camera axes (x right, y down, z optical) in the body FLU frame.
  Eigen::Matrix3d rotation_body_from_camera = Eigen::Matrix3d::Identity();
  // The vehicle's pitch and roll (degrees, aviation convention, see pose.hpp). A camera on a
  // stabilising gimbal is described with zeros here.
  double pitch_deg = 0;
  double roll_deg = 0;
};

struct MotionEstimationOptions {
  // Keypoint localisation noise, full-resolution pixels: the floor under the fit's own residual
  // spread (a fit with few points can look better than it is).
  double pixel_sigma_px = 0.7;
  // Estimate the camera tilts from the images (true), or take the given pitch and roll as exact
  // and fit only heading change, displacement and height ratio (false).
  bool estimate_tilt = true;
  // One-sigma error of the given pitch and roll as a description of the camera's tilt, degrees:
  // the prior of the tilt estimate, or (estimate_tilt false) the error added to the covariance.
  double tilt_prior_sigma_deg = 3.0;
  // One-sigma relative error of the height above ground that scales the displacement.
  double height_sigma_fraction = 0.02;
  // Relative error the ground-plane model itself adds (relief, trees, buildings: points off the
  // plane move differently), as a fraction of the displacement.
  double model_sigma_fraction = 0.02;
  // Correspondences used for the fit (evenly subsampled beyond this): the fit's cost is linear in
  // the count and a few hundred already pin it far below the other error sources.
  int max_points = 400;
  // Rays flatter than this below the horizon (degrees) are dropped: their ground intercept is
  // ill-conditioned.
  double min_ray_depression_deg = 10;
  // Reprojection errors beyond this many pixels count linearly (Huber): trees and buildings are
  // off the plane and must not pull the fit.
  double huber_px = 2.0;
  int max_iterations = 30;

  static const ParameterTable<MotionEstimationOptions>& Parameters();
  Status Validate(std::string_view source = "motion_estimation") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

struct GroundMotion {
  // The vehicle's displacement from frame a to frame b in frame a's level frame (x forward along
  // a's heading, y left), metres.
  Eigen::Vector2d displacement_level_m = Eigen::Vector2d::Zero();
  // Heading of b minus heading of a, degrees, clockwise positive, in (-180, 180].
  double heading_change_deg = 0;
  // h_b / h_a measured by the image scale (independent of any altimeter).
  double height_ratio = 1;
  double height_a_m = 0;  // the height above ground that scaled the displacement
  // Covariance of (forward m, left m, heading change rad).
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  // The camera tilts of both frames relative to the ground plane, degrees (pitch, roll).
  double pitch_a_deg = 0;
  double roll_a_deg = 0;
  double pitch_b_deg = 0;
  double roll_b_deg = 0;
  int points = 0;               // correspondences in the fit
  double residual_rms_px = 0;   // RMS reprojection error in frame b, pixels
  bool tilt_estimated = false;  // the full fit converged (else the similarity fit is returned)

  // The displacement in ENU (east, north) for a given heading of frame a (degrees clockwise from
  // north).
  Eigen::Vector2d DisplacementEn(double heading_a_deg) const;
};

// The ground intercept of a pixel's ray at unit height below the camera, in the level frame
// (x forward, y left); nullopt when the ray does not point far enough below the horizon.
std::optional<Eigen::Vector2d> GroundRayAtUnitHeight(const ViewGeometry& view,
                                                     const Eigen::Vector2d& pixel,
                                                     double min_depression_deg = 10);

// Rotation taking level-frame (forward, left) vectors to (east, north) for a heading in degrees
// clockwise from north.
Eigen::Matrix2d EnFromLevel(double heading_deg);

// Estimates the motion between the frames of an ACCEPTED registration. `height_a_m` is frame a's
// height above the ground plane (the altimeter's, or carried from earlier frames by the height
// ratios). An error says why no motion could be estimated (registration not accepted, too few
// usable rays, degenerate geometry).
Result<GroundMotion> EstimateGroundMotion(const Registration& registration,
                                          const ViewGeometry& view_a, const ViewGeometry& view_b,
                                          double height_a_m,
                                          const MotionEstimationOptions& options = {});

}  // namespace aeroasis
