#include "aeroasis/core/geodesy.hpp"

#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>

#include "aeroasis/core/pose.hpp"

namespace aeroasis {

bool IsValidLatLon(double lat_deg, double lon_deg) {
  return std::isfinite(lat_deg) && std::isfinite(lon_deg) && lat_deg >= -90.0 && lat_deg <= 90.0 &&
         lon_deg >= -180.0 && lon_deg <= 180.0;
}

struct LocalFrame::Impl {
  GeographicLib::LocalCartesian projection;
};

LocalFrame::LocalFrame(const GeoPoint& origin, const Ellipsoid& body)
    : origin_(origin),
      body_(body),
      impl_(std::make_shared<const Impl>(Impl{GeographicLib::LocalCartesian(
          origin.lat_deg, origin.lon_deg, origin.alt_m,
          GeographicLib::Geocentric(body.equatorial_radius_m, body.flattening))})) {}

Eigen::Vector3d LocalFrame::ToEnu(const GeoPoint& p) const {
  Eigen::Vector3d enu;
  impl_->projection.Forward(p.lat_deg, p.lon_deg, p.alt_m, enu.x(), enu.y(), enu.z());
  return enu;
}

GeoPoint LocalFrame::ToGeo(const Eigen::Vector3d& enu_m) const {
  GeoPoint p;
  impl_->projection.Reverse(enu_m.x(), enu_m.y(), enu_m.z(), p.lat_deg, p.lon_deg, p.alt_m);
  return p;
}

namespace {

// The geodesic solver of a body. Building one computes its series coefficients, which costs
// more than the inverse problem itself, and onboard analysis asks for thousands of distances
// per frame: each thread keeps the last body's solver (a mission has one body).
const GeographicLib::Geodesic& GeodesicOf(const Ellipsoid& body) {
  thread_local Ellipsoid cached_body = Ellipsoid::Wgs84();
  thread_local GeographicLib::Geodesic geodesic(cached_body.equatorial_radius_m,
                                                cached_body.flattening);
  if (body.equatorial_radius_m != cached_body.equatorial_radius_m ||
      body.flattening != cached_body.flattening) {
    cached_body = body;
    geodesic = GeographicLib::Geodesic(body.equatorial_radius_m, body.flattening);
  }
  return geodesic;
}

}  // namespace

double SurfaceDistanceM(const GeoPoint& a, const GeoPoint& b, const Ellipsoid& body) {
  double s12 = 0;
  GeodesicOf(body).Inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg, s12);
  return s12;
}

double BearingDeg(const GeoPoint& a, const GeoPoint& b, const Ellipsoid& body) {
  double azi1 = 0, azi2 = 0;
  GeodesicOf(body).Inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg, azi1, azi2);
  return WrapDeg360(azi1);
}

}  // namespace aeroasis
