#include "aeroasis/core/geodesy.hpp"

#include <gtest/gtest.h>

#include "aeroasis/core/pose.hpp"

namespace aeroasis {
namespace {

TEST(LocalFrame, RoundTripsGeoThroughEnuToMillimetres) {
  const LocalFrame frame({34.5975, -117.3830, 850.0});
  for (const GeoPoint p : {GeoPoint{34.60, -117.38, 1000.0}, GeoPoint{34.55, -117.45, 700.0},
                           GeoPoint{34.5975, -117.3830, 850.0}}) {
    const GeoPoint back = frame.ToGeo(frame.ToEnu(p));
    EXPECT_NEAR(back.lat_deg, p.lat_deg, 1e-9);
    EXPECT_NEAR(back.lon_deg, p.lon_deg, 1e-9);
    EXPECT_NEAR(back.alt_m, p.alt_m, 1e-3);
  }
}

TEST(LocalFrame, EastAndNorthAxesPointTheRightWay) {
  const LocalFrame frame({34.5975, -117.3830, 850.0});
  const Eigen::Vector3d east = frame.ToEnu({34.5975, -117.3730, 850.0});
  const Eigen::Vector3d north = frame.ToEnu({34.6075, -117.3830, 850.0});
  // 0.01 deg of longitude at 34.6 N is about 917 m; 0.01 deg of latitude about 1109 m.
  EXPECT_NEAR(east.x(), 917.0, 3.0);
  EXPECT_NEAR(east.y(), 0.0, 0.5);
  EXPECT_NEAR(north.y(), 1109.0, 3.0);
  EXPECT_NEAR(north.x(), 0.0, 0.5);
  // The tangent plane drops away from the curved surface: a point at the origin's height is lower.
  EXPECT_LT(east.z(), 0.0);
}

TEST(SurfaceDistance, AgreesWithTheLocalFrameOverShortLegs) {
  const GeoPoint a{34.5975, -117.3830, 850.0};
  const GeoPoint b{34.5990, -117.3650, 850.0};
  const LocalFrame frame(a);
  const Eigen::Vector3d enu = frame.ToEnu(b);
  EXPECT_NEAR(SurfaceDistanceM(a, b), enu.head<2>().norm(), 0.5);
  EXPECT_NEAR(BearingDeg(a, b), HeadingDegOf(enu.head<2>()), 0.05);
}

TEST(Ellipsoid, TitanDegreesAreShorterThanEarthDegrees) {
  const GeoPoint a{-10.0, 167.0, 0.0};
  const GeoPoint b{-10.0, 168.0, 0.0};
  const double titan_m = SurfaceDistanceM(a, b, Ellipsoid::Titan());
  EXPECT_NEAR(titan_m, 2574730.0 * DegToRad(1.0) * std::cos(DegToRad(10.0)), 5.0);
  EXPECT_GT(SurfaceDistanceM(a, b), 2.4 * titan_m);
  const LocalFrame titan({-10.0, 167.0, 0.0}, Ellipsoid::Titan());
  const GeoPoint back = titan.ToGeo(titan.ToEnu({-10.2, 167.3, 6000.0}));
  EXPECT_NEAR(back.lat_deg, -10.2, 1e-9);
  EXPECT_NEAR(back.lon_deg, 167.3, 1e-9);
  EXPECT_NEAR(back.alt_m, 6000.0, 1e-3);
}

TEST(Attitude, HeadingMapsBodyForwardOntoTheCompassDirection) {
  const Eigen::Vector3d fwd_east = RotationEnuFromBody({90.0, 0.0, 0.0}) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(fwd_east.x(), 1.0, 1e-12);
  const Eigen::Vector3d fwd_north = RotationEnuFromBody({0.0, 0.0, 0.0}) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(fwd_north.y(), 1.0, 1e-12);
  // Nose up raises the forward axis; right wing down lowers the right (-y) axis.
  const Eigen::Vector3d nose = RotationEnuFromBody({0.0, 10.0, 0.0}) * Eigen::Vector3d::UnitX();
  EXPECT_GT(nose.z(), 0.17);
  const Eigen::Vector3d right = RotationEnuFromBody({0.0, 0.0, 10.0}) * -Eigen::Vector3d::UnitY();
  EXPECT_LT(right.z(), -0.17);
}

TEST(Angles, WrapIntoTheirRanges) {
  EXPECT_DOUBLE_EQ(WrapDeg180(190.0), -170.0);
  EXPECT_DOUBLE_EQ(WrapDeg180(-180.0), 180.0);
  EXPECT_DOUBLE_EQ(WrapDeg360(-10.0), 350.0);
  EXPECT_DOUBLE_EQ(WrapDeg360(720.0), 0.0);
  EXPECT_NEAR(HeadingDegOf(UnitVectorOfHeading(233.0)), 233.0, 1e-9);
}

}  // namespace
}  // namespace aeroasis
