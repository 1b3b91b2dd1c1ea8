#pragma once
// A camera pose by its parts, for tests that place cameras over a terrain.
#include <Eigen/Core>

#include "aeroasis/core/pose.hpp"

namespace aeroasis::testing {

inline Pose PoseAt(const Eigen::Vector3d& position_enu_m, double yaw_deg, double pitch_deg,
                   double roll_deg) {
  Pose pose;
  pose.position_enu_m = position_enu_m;
  pose.attitude = {yaw_deg, pitch_deg, roll_deg};
  return pose;
}

}  // namespace aeroasis::testing
