// The chord bound the analysis uses to skip geodesic distance tests that cannot pass.
#include "surface_chord.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/pose.hpp"

namespace aeroasis {
namespace {

TEST(SurfaceChord, NeverExceedsTheGeodesicAndTellsFarPointsApart) {
  // Pairs from metres to thousands of kilometres apart, on Earth and on Titan, near the date line
  // and a pole: the chord never claims more than the geodesic, and settles pairs clearly beyond
  // the distance asked.
  for (const Ellipsoid& body : {Ellipsoid::Wgs84(), Ellipsoid::Titan()}) {
    for (const GeoPoint a : {GeoPoint{34.5975, -117.383, 0}, GeoPoint{-10.25, 167.6, 0},
                             GeoPoint{0.0, 179.9999, 0}, GeoPoint{89.99, 10.0, 0}}) {
      for (const GeoPoint b :
           {GeoPoint{a.lat_deg + 1e-5, a.lon_deg, 0}, GeoPoint{a.lat_deg, a.lon_deg + 0.002, 0},
            GeoPoint{a.lat_deg - 0.01, WrapDeg180(a.lon_deg + 0.03), 0},
            GeoPoint{std::clamp(a.lat_deg - 20, -90.0, 90.0), WrapDeg180(a.lon_deg + 40), 0}}) {
        const double d = SurfaceDistanceM(a, b, body);
        const Eigen::Vector3d pa = SurfacePointCartesianM(a, body);
        const Eigen::Vector3d pb = SurfacePointCartesianM(b, body);
        EXPECT_FALSE(SurfaceDistanceCertainlyExceeds(pa, pb, d)) << d;
        EXPECT_FALSE(SurfaceDistanceCertainlyExceeds(pa, pb, d * (1 + 1e-6))) << d;
        // Within a few kilometres the chord is the distance to well under a millimetre.
        if (d < 5000) {
          EXPECT_TRUE(SurfaceDistanceCertainlyExceeds(pa, pb, d - 1e-3)) << d;
        }
        EXPECT_TRUE(SurfaceDistanceCertainlyExceeds(pa, pb, 0.9 * d)) << d;
      }
    }
  }
}

}  // namespace
}  // namespace aeroasis
