#pragma once
#include <Eigen/Core>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/sim/world_spec.hpp"

namespace aeroasis {

// A seeded wind field over the mission area: a mean flow whose direction shifts now and then,
// a spatially varying component, gusts (an Ornstein-Uhlenbeck process in time), and shear with
// altitude. Wind(p, t) depends only on (seed, p, t), never on the order of queries, so the same
// seed gives the same weather to every policy flown through it.
class WindField {
 public:
  WindField(const WindSpec& spec, std::uint64_t seed, double base_altitude_m);

  // The air's velocity over the ground (ENU, m/s) at a point and time.
  Eigen::Vector3d Wind(const Eigen::Vector3d& position_enu_m, MissionTime t) const;
  // The wind without gusts and without future shifts: what a forecast made at t = 0 would know.
  Eigen::Vector3d MeanWind(const Eigen::Vector3d& position_enu_m) const;
  const WindSpec& spec() const { return spec_; }

 private:
  double DirectionOffsetDeg(MissionTime t) const;
  Eigen::Vector2d Gust(MissionTime t) const;
  Eigen::Vector2d Spatial(const Eigen::Vector2d& p) const;
  void ExtendTo(MissionTime t) const;

  WindSpec spec_;
  std::uint64_t seed_;
  double base_altitude_m_;
  double gust_step_s_;
  struct Mode {
    Eigen::Vector2d wave_vector;  // rad/m
    Eigen::Vector2d amplitude;    // m/s
    double phase;
  };
  std::vector<Mode> modes_;
  // Generated in time order on first need; a pure function of the seed.
  mutable std::vector<Eigen::Vector2d> gusts_;
  mutable std::vector<double> shift_offsets_deg_;
  mutable std::vector<double> shift_times_s_;
  mutable Rng gust_rng_;
  mutable Rng shift_rng_;
};

}  // namespace aeroasis
