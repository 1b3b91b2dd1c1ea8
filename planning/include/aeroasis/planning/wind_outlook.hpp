#pragma once
// The winds ahead, for a planner that is told them rather than estimating them: the campaign's
// clairvoyant oracle. With an outlook the planner costs each leg in the wind along it (with no
// band for the wind's uncertainty: it is known) and holding station in the winds where the plan
// ends, in place of the executive's one smoothed estimate.
#include <Eigen/Core>
#include <vector>

#include "aeroasis/core/clock.hpp"

namespace aeroasis {

class WindOutlook {
 public:
  virtual ~WindOutlook() = default;
  // The mean wind (east, north; m/s) along the leg between two places (local ENU, metres) over
  // [from_s, to_s].
  virtual Eigen::Vector2d LegWindEnMps(const Eigen::Vector2d& from_en_m,
                                       const Eigen::Vector2d& to_en_m, MissionTime from_s,
                                       MissionTime to_s) const = 0;
  // Samples of the wind speed (m/s) over [from_s, to_s] at these places (local ENU, metres), at
  // least one: holding station costs the mean of a cubic of the speed, not the cubic of its mean.
  virtual std::vector<double> HoldWindSpeedsMps(const std::vector<Eigen::Vector2d>& places_en_m,
                                                MissionTime from_s, MissionTime to_s) const = 0;
};

}  // namespace aeroasis
