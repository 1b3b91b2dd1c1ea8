#pragma once
// Wind-aware traverse estimates: how long a leg takes and what it costs, from the commanded
// airspeed, the current wind estimate and the vehicle's power model. A headwind leg is predicted
// longer.
#include <Eigen/Core>

#include "aeroasis/vehicle/profile.hpp"

namespace aeroasis {

struct TraverseEstimate {
  double duration_s = 0;
  double energy_wh = 0;
  double ground_speed_mps = 0;
  bool reachable = true;  // false when the wind is too strong to make way along the leg
};

class TraverseModel {
 public:
  // Legs slower than this over the ground count as unreachable.
  static constexpr double kMinGroundSpeedMps = 0.05;

  TraverseModel(const VehicleProfile& profile, double airspeed_mps, double altitude_m,
                const Eigen::Vector2d& wind_en_mps);

  // Ground speed along the direction from `from` to `to` when crabbing into the crosswind so the
  // track stays on the leg: w.u + sqrt(V^2 - |w x u|^2).
  TraverseEstimate Leg(const Eigen::Vector2d& from_en_m, const Eigen::Vector2d& to_en_m) const;
  // The same leg in another wind than the model's (a wind known along that leg).
  TraverseEstimate Leg(const Eigen::Vector2d& from_en_m, const Eigen::Vector2d& to_en_m,
                       const Eigen::Vector2d& wind_en_mps) const;
  // Power drawn while holding station over a point in this wind (flying into it at wind speed).
  double StationKeepPowerW() const;
  double CruisePowerW() const;
  const Eigen::Vector2d& wind_en_mps() const { return wind_en_mps_; }
  double airspeed_mps() const { return airspeed_mps_; }

 private:
  VehicleProfile profile_;
  double airspeed_mps_;
  double altitude_m_;
  Eigen::Vector2d wind_en_mps_;
};

}  // namespace aeroasis
