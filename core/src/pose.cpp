#include "aeroasis/core/pose.hpp"

#include <cmath>

namespace aeroasis {

Eigen::Matrix3d RotationEnuFromBody(const Attitude& attitude) {
  // Heading is clockwise from north; the ENU yaw of the forward axis is counter-clockwise from
  // east.
  const double enu_yaw_rad = DegToRad(90.0 - attitude.yaw_deg);
  // Body FLU: nose-up pitch turns +x toward +z, a negative rotation about +y (left).
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(enu_yaw_rad, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(-DegToRad(attitude.pitch_deg), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(DegToRad(attitude.roll_deg), Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  return r;
}

double HeadingDegOf(const Eigen::Vector2d& v_en) {
  if (v_en.squaredNorm() == 0.0) return 0.0;
  return WrapDeg360(RadToDeg(std::atan2(v_en.x(), v_en.y())));
}

Eigen::Vector2d UnitVectorOfHeading(double heading_deg) {
  const double h = DegToRad(heading_deg);
  return {std::sin(h), std::cos(h)};
}

double WrapDeg180(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w <= -180.0) w += 360.0;
  if (w > 180.0) w -= 360.0;
  return w;
}

double WrapDeg360(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w < 0.0) w += 360.0;
  if (w >= 360.0) w -= 360.0;
  return w;
}

}  // namespace aeroasis
