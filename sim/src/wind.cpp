#include "aeroasis/sim/wind.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "aeroasis/core/pose.hpp"

namespace aeroasis {
namespace {
constexpr int kSpatialModes = 4;
// A shift is a front passing: the direction swings over this long rather than jumping.
constexpr double kShiftTransitionS = 60.0;
}  // namespace

WindField::WindField(const WindSpec& spec, std::uint64_t seed, double base_altitude_m)
    : spec_(spec),
      seed_(seed),
      base_altitude_m_(base_altitude_m),
      gust_step_s_(std::max(0.25, spec.gust_timescale_s / 10.0)),
      gust_rng_(Rng(seed).Fork("wind.gusts")),
      shift_rng_(Rng(seed).Fork("wind.shifts")) {
  Rng rng = Rng(seed).Fork("wind.spatial");
  const double k = 2.0 * kPi / spec.spatial_scale_m;
  for (int i = 0; i < kSpatialModes; ++i) {
    const double dir = rng.Uniform(0, 2 * kPi);
    const double scale = rng.Uniform(0.7, 1.4);
    Mode m;
    m.wave_vector = Eigen::Vector2d(std::cos(dir), std::sin(dir)) * k * scale;
    const double amp_dir = rng.Uniform(0, 2 * kPi);
    // Amplitudes chosen so the spatial component's RMS equals spatial_variation_mps.
    m.amplitude = Eigen::Vector2d(std::cos(amp_dir), std::sin(amp_dir)) *
                  (spec.spatial_variation_mps * std::sqrt(2.0 / kSpatialModes));
    m.phase = rng.Uniform(0, 2 * kPi);
    modes_.push_back(m);
  }
  gusts_.push_back(Eigen::Vector2d(gust_rng_.Normal(0, spec.gust_stddev_mps),
                                   gust_rng_.Normal(0, spec.gust_stddev_mps)));
  shift_times_s_.push_back(0.0);
  shift_offsets_deg_.push_back(0.0);
}

void WindField::ExtendTo(MissionTime t) const {
  const auto needed = static_cast<std::size_t>(std::ceil(std::max(0.0, t) / gust_step_s_)) + 2;
  // Exact discretisation of an OU process: stationary std-dev and correlation time as specified.
  const double phi = std::exp(-gust_step_s_ / spec_.gust_timescale_s);
  const double innovation = spec_.gust_stddev_mps * std::sqrt(1.0 - phi * phi);
  while (gusts_.size() < needed) {
    const Eigen::Vector2d& last = gusts_.back();
    gusts_.push_back(Eigen::Vector2d(phi * last.x() + gust_rng_.Normal(0, innovation),
                                     phi * last.y() + gust_rng_.Normal(0, innovation)));
  }
  if (spec_.shift_interval_s > 0) {
    while (shift_times_s_.back() <= t + kShiftTransitionS) {
      // Exponential spacing (a Poisson process of fronts); offsets mean-revert so the prevailing
      // direction persists over a long mission.
      const double gap =
          -std::log(1.0 - shift_rng_.Uniform(0.0, 0.999999)) * spec_.shift_interval_s;
      shift_times_s_.push_back(shift_times_s_.back() + std::max(gap, kShiftTransitionS));
      shift_offsets_deg_.push_back(0.5 * shift_offsets_deg_.back() +
                                   shift_rng_.Normal(0, spec_.shift_stddev_deg));
    }
  }
}

double WindField::DirectionOffsetDeg(MissionTime t) const {
  if (spec_.shift_interval_s <= 0) return 0.0;
  ExtendTo(t);
  // The last shift that has started by t.
  const auto it = std::upper_bound(shift_times_s_.begin(), shift_times_s_.end(), t);
  const std::size_t i = static_cast<std::size_t>(std::distance(shift_times_s_.begin(), it)) - 1;
  const double prev = i == 0 ? 0.0 : shift_offsets_deg_[i - 1];
  const double x = std::clamp((t - shift_times_s_[i]) / kShiftTransitionS, 0.0, 1.0);
  const double smooth = x * x * (3.0 - 2.0 * x);
  return i == 0 ? 0.0 : prev + (shift_offsets_deg_[i] - prev) * smooth;
}

Eigen::Vector2d WindField::Gust(MissionTime t) const {
  if (spec_.gust_stddev_mps <= 0) return Eigen::Vector2d::Zero();
  ExtendTo(t);
  const double u = std::max(0.0, t) / gust_step_s_;
  const auto i = static_cast<std::size_t>(u);
  const double f = u - static_cast<double>(i);
  return gusts_[i] * (1.0 - f) + gusts_[i + 1] * f;
}

Eigen::Vector2d WindField::Spatial(const Eigen::Vector2d& p) const {
  Eigen::Vector2d w = Eigen::Vector2d::Zero();
  for (const Mode& m : modes_) w += m.amplitude * std::sin(m.wave_vector.dot(p) + m.phase);
  return w;
}

Eigen::Vector3d WindField::MeanWind(const Eigen::Vector3d& position_enu_m) const {
  // Blowing FROM from_direction_deg means moving toward the opposite heading.
  const Eigen::Vector2d dir = UnitVectorOfHeading(spec_.from_direction_deg + 180.0);
  const double height_km = (position_enu_m.z() - base_altitude_m_) / 1000.0;
  const double speed = spec_.mean_speed_mps * std::max(0.0, 1.0 + spec_.shear_per_km * height_km);
  const Eigen::Vector2d w = dir * speed + Spatial(position_enu_m.head<2>());
  return {w.x(), w.y(), 0.0};
}

Eigen::Vector3d WindField::Wind(const Eigen::Vector3d& position_enu_m, MissionTime t) const {
  assert(std::isfinite(t));
  const Eigen::Vector2d dir =
      UnitVectorOfHeading(spec_.from_direction_deg + 180.0 + DirectionOffsetDeg(t));
  const double height_km = (position_enu_m.z() - base_altitude_m_) / 1000.0;
  const double speed = spec_.mean_speed_mps * std::max(0.0, 1.0 + spec_.shear_per_km * height_km);
  const Eigen::Vector2d w = dir * speed + Spatial(position_enu_m.head<2>()) + Gust(t);
  return {w.x(), w.y(), 0.0};
}

}  // namespace aeroasis
