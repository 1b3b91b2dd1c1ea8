#pragma once
// The straight chord between two surface points, as a cheap lower bound of their geodesic
// distance (SurfaceDistanceM): no path on the surface is shorter than the chord between its ends,
// and over a few kilometres the two agree to well under a millimetre. The analysis's pairwise
// distance tests use it to settle far-apart pairs without the geodesic solver's iterations.
// Internal to the analysis module.
#include <Eigen/Core>
#include <cmath>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/pose.hpp"

namespace aeroasis {

// The surface point under p (altitude ignored) in body-centred Cartesian metres.
inline Eigen::Vector3d SurfacePointCartesianM(const GeoPoint& p, const Ellipsoid& body) {
  const double f = body.flattening;
  const double e2 = f * (2.0 - f);
  const double lat = DegToRad(p.lat_deg), lon = DegToRad(p.lon_deg);
  const double n = body.equatorial_radius_m / std::sqrt(1.0 - e2 * std::sin(lat) * std::sin(lat));
  return {n * std::cos(lat) * std::cos(lon), n * std::cos(lat) * std::sin(lon),
          n * (1.0 - e2) * std::sin(lat)};
}

// Whether the SurfaceDistanceM between the points at these Cartesian positions is certainly
// greater than distance_m (false: it may or may not be). The margin keeps rounding (about 1e-9 m
// on coordinates of 1e6 m) on the safe side.
inline bool SurfaceDistanceCertainlyExceeds(const Eigen::Vector3d& a_cartesian_m,
                                            const Eigen::Vector3d& b_cartesian_m,
                                            double distance_m) {
  return (a_cartesian_m - b_cartesian_m).norm() * (1.0 - 1e-9) - 1e-6 > distance_m;
}

}  // namespace aeroasis
