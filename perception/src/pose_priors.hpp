#pragma once
// Ceres cost terms shared by the mosaic's refinement and the terrain's bundle adjustment
// (internal): a camera rotation near its estimate, with separate sigmas for tilt and heading.
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "aeroasis/vehicle/image.hpp"

namespace aeroasis::perception_internal {

// The small world-frame rotation from the estimate to the variable (a unit quaternion in Eigen's
// x, y, z, w order), about east and north (tilt) and about up (heading), each over its sigma.
struct OrientationPrior {
  Eigen::Quaterniond prior_inverse;
  double inv_sigma_tilt_rad;
  double inv_sigma_heading_rad;

  template <typename T>
  bool operator()(const T* q, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    const Eigen::Quaternion<T> delta = rotation * prior_inverse.cast<T>();
    const T wxyz[4] = {delta.w(), delta.x(), delta.y(), delta.z()};
    T aa[3];
    ceres::QuaternionToAngleAxis(wxyz, aa);
    r[0] = aa[0] * inv_sigma_tilt_rad;
    r[1] = aa[1] * inv_sigma_tilt_rad;
    r[2] = aa[2] * inv_sigma_heading_rad;
    return true;
  }
};

// A pixel's ray in the camera frame (z = 1).
inline Eigen::Vector3d CameraRay(const CameraIntrinsics& k, const Eigen::Vector2d& pixel) {
  return {(pixel.x() - k.cx_px) / k.fx_px, (pixel.y() - k.cy_px) / k.fy_px, 1.0};
}

}  // namespace aeroasis::perception_internal
