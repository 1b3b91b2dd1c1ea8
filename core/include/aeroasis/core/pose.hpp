#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace aeroasis {

// Frame conventions used everywhere in aeroasis:
//  - world: local ENU (x east, y north, z up), metres;
//  - body:  FLU (x forward, y left, z up), fixed to the gondola;
//  - camera: OpenCV (x right, y down, z along the optical axis).
// Attitude is given the aviation way: yaw = heading in degrees clockwise from north, pitch positive
// nose up, roll positive right wing down. Rotations are Eigen (Hamilton) matrices/quaternions.
struct Attitude {
  double yaw_deg = 0.0;
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
};

// Rotation taking body-FLU vectors to world-ENU vectors.
Eigen::Matrix3d RotationEnuFromBody(const Attitude& attitude);

struct Pose {
  Eigen::Vector3d position_enu_m = Eigen::Vector3d::Zero();
  Attitude attitude;
};

// Heading (deg clockwise from north) of a horizontal ENU vector; 0 for a zero vector.
double HeadingDegOf(const Eigen::Vector2d& v_en);
// Unit horizontal ENU vector pointing along a heading.
Eigen::Vector2d UnitVectorOfHeading(double heading_deg);
// Wraps an angle in degrees to (-180, 180].
double WrapDeg180(double deg);
// Wraps an angle in degrees to [0, 360).
double WrapDeg360(double deg);

constexpr double kPi = 3.14159265358979323846;
constexpr double DegToRad(double deg) { return deg * kPi / 180.0; }
constexpr double RadToDeg(double rad) { return rad * 180.0 / kPi; }

}  // namespace aeroasis
