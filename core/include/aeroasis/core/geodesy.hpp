#pragma once
#include <Eigen/Core>
#include <memory>

namespace aeroasis {

// A WGS84 position: latitude/longitude in degrees, altitude in metres above the ellipsoid
// (for a generated world the ellipsoid stands in for the reference surface).
struct GeoPoint {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;
};

bool IsValidLatLon(double lat_deg, double lon_deg);

// The reference ellipsoid of the body flown over: latitude and longitude mean different distances
// on Earth and on Titan.
struct Ellipsoid {
  double equatorial_radius_m = 6378137.0;
  double flattening = 1.0 / 298.257223563;
  static Ellipsoid Wgs84() { return {}; }
  static Ellipsoid Titan() { return {2574730.0, 0.0}; }  // IAU mean radius, a sphere
};

// A local East-North-Up tangent frame (x east, y north, z up, metres) anchored at an origin.
// All vehicle dynamics, terrain maps and planning geometry use one such frame per mission.
class LocalFrame {
 public:
  explicit LocalFrame(const GeoPoint& origin, const Ellipsoid& body = Ellipsoid::Wgs84());
  const GeoPoint& origin() const { return origin_; }
  const Ellipsoid& body() const { return body_; }
  Eigen::Vector3d ToEnu(const GeoPoint& p) const;
  GeoPoint ToGeo(const Eigen::Vector3d& enu_m) const;

 private:
  struct Impl;
  GeoPoint origin_;
  Ellipsoid body_;
  std::shared_ptr<const Impl> impl_;
};

// Geodesic (ellipsoidal) distance along the surface, ignoring altitude.
double SurfaceDistanceM(const GeoPoint& a, const GeoPoint& b,
                        const Ellipsoid& body = Ellipsoid::Wgs84());
// Initial bearing from a to b, degrees clockwise from true north in [0, 360).
double BearingDeg(const GeoPoint& a, const GeoPoint& b, const Ellipsoid& body = Ellipsoid::Wgs84());

}  // namespace aeroasis
