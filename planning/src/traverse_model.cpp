#include "aeroasis/planning/traverse_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace aeroasis {

TraverseModel::TraverseModel(const VehicleProfile& profile, double airspeed_mps, double altitude_m,
                             const Eigen::Vector2d& wind_en_mps)
    : profile_(profile),
      airspeed_mps_(airspeed_mps),
      altitude_m_(altitude_m),
      wind_en_mps_(wind_en_mps) {}

double TraverseModel::CruisePowerW() const {
  return profile_.CruisePowerW(airspeed_mps_, altitude_m_);
}

double TraverseModel::StationKeepPowerW() const {
  return profile_.HoldPowerW(wind_en_mps_.norm(), altitude_m_);
}

TraverseEstimate TraverseModel::Leg(const Eigen::Vector2d& from_en_m,
                                    const Eigen::Vector2d& to_en_m) const {
  return Leg(from_en_m, to_en_m, wind_en_mps_);
}

TraverseEstimate TraverseModel::Leg(const Eigen::Vector2d& from_en_m,
                                    const Eigen::Vector2d& to_en_m,
                                    const Eigen::Vector2d& wind_en_mps) const {
  TraverseEstimate e;
  const Eigen::Vector2d d = to_en_m - from_en_m;
  const double length = d.norm();
  if (length < 1e-9) return e;
  const Eigen::Vector2d u = d / length;
  const double along = wind_en_mps.dot(u);
  const double cross2 = wind_en_mps.squaredNorm() - along * along;
  const double v2 = airspeed_mps_ * airspeed_mps_;
  e.ground_speed_mps = cross2 < v2 ? along + std::sqrt(v2 - cross2) : 0.0;
  if (e.ground_speed_mps < kMinGroundSpeedMps) {
    e.reachable = false;
    e.duration_s = std::numeric_limits<double>::infinity();
    e.energy_wh = std::numeric_limits<double>::infinity();
    return e;
  }
  e.duration_s = length / e.ground_speed_mps;
  e.energy_wh = CruisePowerW() * e.duration_s / 3600.0;
  return e;
}

}  // namespace aeroasis
