#include "aeroasis/vehicle/camera_mount.hpp"

namespace aeroasis {

Eigen::Matrix3d NadirRotationBodyFromCamera() {
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);
  r.col(1) = Eigen::Vector3d(-1.0, 0.0, 0.0);
  r.col(2) = Eigen::Vector3d(0.0, 0.0, -1.0);
  return r;
}

}  // namespace aeroasis
