// The navigation filter (EKF). The pipeline that feeds it is in visual_navigator.cpp.
#include "aeroasis/perception/navigation_filter.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <cassert>
#include <cmath>

#include "aeroasis/core/pose.hpp"

namespace aeroasis {

const char* NavigationStatusName(NavigationStatus status) {
  switch (status) {
    case NavigationStatus::kTracked:
      return "tracked";
    case NavigationStatus::kCoasting:
      return "coasting";
    case NavigationStatus::kLost:
      return "lost";
  }
  return "unknown";
}

const char* UpdateOutcomeName(UpdateOutcome outcome) {
  switch (outcome) {
    case UpdateOutcome::kApplied:
      return "applied";
    case UpdateOutcome::kRejected:
      return "rejected";
    case UpdateOutcome::kHeadingReset:
      return "heading-reset";
    case UpdateOutcome::kUnavailable:
      return "unavailable";
  }
  return "unknown";
}

const ParameterTable<NavigationFilterOptions>& NavigationFilterOptions::Parameters() {
  static const ParameterTable<NavigationFilterOptions> table({
      {"horizontal_accel_sigma_mps2", &NavigationFilterOptions::horizontal_accel_sigma_mps2,
       ParameterRange::Above(0), "m/s per sqrt(s)",
       "velocity random walk: every manoeuvre, without an accelerometer"},
      {"vertical_accel_sigma_mps2", &NavigationFilterOptions::vertical_accel_sigma_mps2,
       ParameterRange::Above(0), "m/s per sqrt(s)", "vertical velocity random walk"},
      {"wind_walk_sigma_mps", &NavigationFilterOptions::wind_walk_sigma_mps,
       ParameterRange::Above(0), "m/s per sqrt(s)", "wind random walk"},
      {"heading_walk_sigma_dps", &NavigationFilterOptions::heading_walk_sigma_dps,
       ParameterRange::Above(0), "deg per sqrt(s)", "heading random walk without a gyro"},
      {"gyro_noise_sigma_dps", &NavigationFilterOptions::gyro_noise_sigma_dps,
       ParameterRange::Above(0), "deg per sqrt(s)", "heading random walk with a gyro"},
      {"scale_walk_sigma", &NavigationFilterOptions::scale_walk_sigma, ParameterRange::Above(0),
       "per sqrt(s)", "IBME log-scale random walk"},
      {"initial_velocity_sigma_mps", &NavigationFilterOptions::initial_velocity_sigma_mps,
       ParameterRange::Above(0), "m/s", "initial velocity uncertainty"},
      {"initial_wind_sigma_mps", &NavigationFilterOptions::initial_wind_sigma_mps,
       ParameterRange::Above(0), "m/s", "initial wind uncertainty"},
      {"initial_scale_sigma", &NavigationFilterOptions::initial_scale_sigma,
       ParameterRange::Above(0), "",
       "initial IBME log-scale uncertainty (intrinsics and altimeter scale)"},
      {"compass_sigma_deg", &NavigationFilterOptions::compass_sigma_deg, ParameterRange::Above(0),
       "deg", "compass noise"},
      {"baro_sigma_m", &NavigationFilterOptions::baro_sigma_m, ParameterRange::Above(0), "m",
       "barometric altitude noise"},
      {"airspeed_sigma_mps", &NavigationFilterOptions::airspeed_sigma_mps, ParameterRange::Above(0),
       "m/s", "airspeed noise"},
      {"sideslip_sigma_deg", &NavigationFilterOptions::sideslip_sigma_deg, ParameterRange::Above(0),
       "deg", "sideslip noise"},
      {"gps_velocity_sigma_mps", &NavigationFilterOptions::gps_velocity_sigma_mps,
       ParameterRange::Above(0), "m/s", "GPS velocity noise"},
      {"use_gps_velocity",
       &NavigationFilterOptions::use_gps_velocity,
       {},
       "",
       "fuse GPS velocity as well as position"},
      {"gate_chi2_1dof", &NavigationFilterOptions::gate_chi2_1dof, ParameterRange::Above(0),
       "chi-square", "innovation gate of a 1-dof measurement"},
      {"gate_chi2_2dof", &NavigationFilterOptions::gate_chi2_2dof, ParameterRange::Above(0),
       "chi-square", "innovation gate of a 2-dof measurement"},
      {"gate_chi2_3dof", &NavigationFilterOptions::gate_chi2_3dof, ParameterRange::Above(0),
       "chi-square", "innovation gate of a 3-dof measurement"},
      {"gate_chi2_motion", &NavigationFilterOptions::gate_chi2_motion, ParameterRange::Above(0),
       "chi-square", "gate of an IBME motion against the prediction (gross disagreement)"},
      {"heading_reset_sigma_deg", &NavigationFilterOptions::heading_reset_sigma_deg,
       ParameterRange::Above(0), "deg",
       "this uncertain, a compass outside the gate resets the heading"},
      {"tracked_timeout_s", &NavigationFilterOptions::tracked_timeout_s, ParameterRange::Above(0),
       "s", "tracked until this long without a position fix"},
      {"lost_position_sigma_m", &NavigationFilterOptions::lost_position_sigma_m,
       ParameterRange::Above(0), "m", "lost beyond this position uncertainty"},
  });
  return table;
}

Status NavigationFilterOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

namespace {

// State layout. Heading in radians clockwise from north; scale is the log of true / IBME
// displacement; the clone is the keyframe's east, north and heading.
enum Index : int {
  kPe = 0,
  kPn,
  kPu,
  kVe,
  kVn,
  kVu,
  kWe,
  kWn,
  kPsi,
  kScale,
  kCe,
  kCn,
  kCpsi,
  kStateSize
};
using StateVector = Eigen::Matrix<double, kStateSize, 1>;
using StateMatrix = Eigen::Matrix<double, kStateSize, kStateSize>;

double WrapRad(double a) { return DegToRad(WrapDeg180(RadToDeg(a))); }

// (east, north) -> (forward, left) for a heading in radians, and its derivative by the heading.
Eigen::Matrix2d LevelFromEn(double psi) {
  const double s = std::sin(psi);
  const double c = std::cos(psi);
  Eigen::Matrix2d m;
  m << s, c, -c, s;
  return m;
}
Eigen::Matrix2d LevelFromEnDerivative(double psi) {
  const double s = std::sin(psi);
  const double c = std::cos(psi);
  Eigen::Matrix2d m;
  m << c, -s, s, c;
  return m;
}

}  // namespace

struct NavigationFilter::State {
  bool initialized = false;
  MissionTime t = 0;
  StateVector x = StateVector::Zero();
  StateMatrix p = StateMatrix::Identity();
  MissionTime last_fix_t = -1e300;
  bool ever_fixed = false;

  // Kalman update in Joseph form. `angle_rows` marks innovation rows that are angles (wrapped).
  template <int M>
  UpdateOutcome Update(Eigen::Matrix<double, M, 1> innovation,
                       const Eigen::Matrix<double, M, kStateSize>& h,
                       const Eigen::Matrix<double, M, M>& r, double gate_chi2) {
    if (!innovation.allFinite() || !h.allFinite() || !r.allFinite()) {
      return UpdateOutcome::kUnavailable;
    }
    const Eigen::Matrix<double, M, M> s = h * p * h.transpose() + r;
    const Eigen::LDLT<Eigen::Matrix<double, M, M>> ldlt(s);
    if (ldlt.info() != Eigen::Success) return UpdateOutcome::kUnavailable;
    const double nis = innovation.dot(ldlt.solve(innovation));
    if (gate_chi2 > 0 && !(nis <= gate_chi2)) return UpdateOutcome::kRejected;
    const Eigen::Matrix<double, kStateSize, M> k =
        ldlt.solve(h * p).transpose();  // P H^T S^-1 (S and P symmetric)
    x += k * innovation;
    x(kPsi) = WrapRad(x(kPsi));
    x(kCpsi) = WrapRad(x(kCpsi));
    const StateMatrix ikh = StateMatrix::Identity() - k * h;
    p = ikh * p * ikh.transpose() + k * r * k.transpose();
    p = 0.5 * (p + p.transpose());
    return UpdateOutcome::kApplied;
  }
};

NavigationFilter::NavigationFilter(const LocalFrame& frame, NavigationFilterOptions options)
    : frame_(frame), options_(options), s_(std::make_unique<State>()) {
  assert(options_.Validate());
}
NavigationFilter::~NavigationFilter() = default;
NavigationFilter::NavigationFilter(NavigationFilter&&) noexcept = default;
NavigationFilter& NavigationFilter::operator=(NavigationFilter&&) noexcept = default;

bool NavigationFilter::initialized() const { return s_->initialized; }

void NavigationFilter::Initialize(MissionTime t, const Eigen::Vector3d& position_enu_m,
                                  double position_sigma_m, double heading_deg,
                                  double heading_sigma_deg) {
  State& s = *s_;
  s = State{};
  s.initialized = true;
  s.t = t;
  s.x.segment<3>(kPe) = position_enu_m;
  s.x(kPsi) = WrapRad(DegToRad(heading_deg));
  s.x(kCe) = position_enu_m.x();
  s.x(kCn) = position_enu_m.y();
  s.x(kCpsi) = s.x(kPsi);
  s.p.setZero();
  const double pos_var = position_sigma_m * position_sigma_m;
  s.p(kPe, kPe) = s.p(kPn, kPn) = pos_var;
  s.p(kPu, kPu) = 2.25 * pos_var;
  for (int i = kVe; i <= kVu; ++i) {
    s.p(i, i) = std::pow(options_.initial_velocity_sigma_mps, 2);
  }
  s.p(kWe, kWe) = s.p(kWn, kWn) = std::pow(options_.initial_wind_sigma_mps, 2);
  s.p(kPsi, kPsi) = std::pow(DegToRad(heading_sigma_deg), 2);
  s.p(kScale, kScale) = std::pow(options_.initial_scale_sigma, 2);
  // The clone is the same quantity as the state it copies: fully correlated.
  s.p(kCe, kCe) = s.p(kCn, kCn) = s.p(kCe, kPe) = s.p(kPe, kCe) = s.p(kCn, kPn) = s.p(kPn, kCn) =
      pos_var;
  s.p(kCpsi, kCpsi) = s.p(kCpsi, kPsi) = s.p(kPsi, kCpsi) = s.p(kPsi, kPsi);
  if (position_sigma_m < options_.lost_position_sigma_m) {
    s.last_fix_t = t;
    s.ever_fixed = true;
  }
}

void NavigationFilter::Predict(MissionTime t, const std::optional<ImuReading>& imu) {
  State& s = *s_;
  if (!s.initialized || !(t > s.t)) return;
  const double dt = t - s.t;
  StateMatrix f = StateMatrix::Identity();
  for (int i = 0; i < 3; ++i) f(kPe + i, kVe + i) = dt;
  s.x.segment<3>(kPe) += dt * s.x.segment<3>(kVe);
  double heading_q = std::pow(DegToRad(options_.heading_walk_sigma_dps), 2) * dt;
  if (imu && imu->gyro_body_radps.allFinite()) {
    // FLU z is up: a positive yaw rate turns the nose left, which lowers a clockwise heading.
    // (Small pitch and roll: the body z rate stands for the heading rate.)
    s.x(kPsi) = WrapRad(s.x(kPsi) - imu->gyro_body_radps.z() * dt);
    heading_q = std::pow(DegToRad(options_.gyro_noise_sigma_dps), 2) * dt;
  }
  // Continuous white-noise acceleration: the position-velocity correlation it builds is what
  // lets a velocity measured at the end of a gap correct the position by the trapezoid rule.
  StateMatrix q = StateMatrix::Zero();
  const double qh = std::pow(options_.horizontal_accel_sigma_mps2, 2);
  const double qv = std::pow(options_.vertical_accel_sigma_mps2, 2);
  for (int i = 0; i < 3; ++i) {
    const double qa = i < 2 ? qh : qv;
    q(kPe + i, kPe + i) = qa * dt * dt * dt / 3.0;
    q(kPe + i, kVe + i) = q(kVe + i, kPe + i) = qa * dt * dt / 2.0;
    q(kVe + i, kVe + i) = qa * dt;
  }
  q(kWe, kWe) = q(kWn, kWn) = std::pow(options_.wind_walk_sigma_mps, 2) * dt;
  q(kPsi, kPsi) = heading_q;
  q(kScale, kScale) = std::pow(options_.scale_walk_sigma, 2) * dt;
  s.p = f * s.p * f.transpose() + q;
  s.t = t;
}

UpdateOutcome NavigationFilter::UpdateGps(const GpsFix& fix) {
  State& s = *s_;
  if (!s.initialized || !(fix.horizontal_sigma_m > 0)) return UpdateOutcome::kUnavailable;
  const Eigen::Vector3d z = frame_.ToEnu(fix.position);
  Eigen::Matrix<double, 3, kStateSize> h = Eigen::Matrix<double, 3, kStateSize>::Zero();
  h(0, kPe) = h(1, kPn) = h(2, kPu) = 1;
  const double sh = fix.horizontal_sigma_m;
  const Eigen::Matrix3d r = Eigen::Vector3d(sh * sh, sh * sh, 2.25 * sh * sh).asDiagonal();
  // No gate: GPS is the reference whenever it is allowed (a gate would let a filter that has
  // wandered off reject the very fix that would bring it back).
  UpdateOutcome out = s.Update<3>(z - s.x.segment<3>(kPe), h, r, 0);
  if (out == UpdateOutcome::kApplied && options_.use_gps_velocity &&
      fix.velocity_enu_mps.allFinite() && fix.velocity_enu_mps.squaredNorm() > 0) {
    Eigen::Matrix<double, 3, kStateSize> hv = Eigen::Matrix<double, 3, kStateSize>::Zero();
    hv(0, kVe) = hv(1, kVn) = hv(2, kVu) = 1;
    const double sv = options_.gps_velocity_sigma_mps;
    const Eigen::Matrix3d rv = Eigen::Vector3d(sv * sv, sv * sv, 4 * sv * sv).asDiagonal();
    s.Update<3>(fix.velocity_enu_mps - s.x.segment<3>(kVe), hv, rv, 0);
  }
  if (out == UpdateOutcome::kApplied) {
    s.last_fix_t = s.t;
    s.ever_fixed = true;
  }
  return out;
}

UpdateOutcome NavigationFilter::UpdateCompass(double heading_deg) {
  State& s = *s_;
  if (!s.initialized || !std::isfinite(heading_deg)) return UpdateOutcome::kUnavailable;
  Eigen::Matrix<double, 1, kStateSize> h = Eigen::Matrix<double, 1, kStateSize>::Zero();
  h(0, kPsi) = 1;
  const double sigma = DegToRad(options_.compass_sigma_deg);
  Eigen::Matrix<double, 1, 1> r;
  r(0, 0) = sigma * sigma;
  Eigen::Matrix<double, 1, 1> y;
  y(0) = WrapRad(DegToRad(heading_deg) - s.x(kPsi));
  const UpdateOutcome out = s.Update<1>(y, h, r, options_.gate_chi2_1dof);
  if (out != UpdateOutcome::kRejected) return out;
  if (std::sqrt(s.p(kPsi, kPsi)) < DegToRad(options_.heading_reset_sigma_deg)) return out;
  // The heading is too uncertain to judge the compass by it (no gyro through a gap): adopt the
  // reading, forgetting the heading's correlations with everything else.
  s.x(kPsi) = DegToRad(WrapDeg180(heading_deg));
  for (int i = 0; i < kStateSize; ++i) {
    if (i == kPsi) continue;
    s.p(kPsi, i) = s.p(i, kPsi) = 0;
  }
  s.p(kPsi, kPsi) = sigma * sigma;
  return UpdateOutcome::kHeadingReset;
}

UpdateOutcome NavigationFilter::UpdateBaro(double altitude_m) {
  State& s = *s_;
  if (!s.initialized || !std::isfinite(altitude_m)) return UpdateOutcome::kUnavailable;
  Eigen::Matrix<double, 1, kStateSize> h = Eigen::Matrix<double, 1, kStateSize>::Zero();
  h(0, kPu) = 1;
  Eigen::Matrix<double, 1, 1> r;
  r(0, 0) = std::pow(options_.baro_sigma_m, 2);
  Eigen::Matrix<double, 1, 1> y;
  // ENU up is the altitude above the origin's, to the curvature drop (centimetres over a
  // flight's few kilometres).
  y(0) = altitude_m - frame_.origin().alt_m - s.x(kPu);
  return s.Update<1>(y, h, r, options_.gate_chi2_1dof);
}

UpdateOutcome NavigationFilter::UpdateAirspeed(const AnemometerReading& reading) {
  State& s = *s_;
  if (!s.initialized || !std::isfinite(reading.airspeed_mps) ||
      !std::isfinite(reading.angle_of_sideslip_deg) || reading.airspeed_mps < 0) {
    return UpdateOutcome::kUnavailable;
  }
  // The vehicle moves through the air along its heading turned by the sideslip (air arriving
  // from the right means the motion through the air points right of the nose):
  //   v_ground - wind = airspeed * u(heading + sideslip),  u(h) = (sin h, cos h).
  const double a = reading.airspeed_mps;
  const double dir = s.x(kPsi) + DegToRad(reading.angle_of_sideslip_deg);
  const Eigen::Vector2d u(std::sin(dir), std::cos(dir));
  const Eigen::Vector2d du(std::cos(dir), -std::sin(dir));
  const Eigen::Vector2d predicted_air = s.x.segment<2>(kVe) - s.x.segment<2>(kWe);
  Eigen::Matrix<double, 2, kStateSize> h = Eigen::Matrix<double, 2, kStateSize>::Zero();
  h(0, kVe) = h(1, kVn) = 1;
  h(0, kWe) = h(1, kWn) = -1;
  h.col(kPsi) = -a * du;
  // Along the air velocity the airspeed's error, across it the direction's (heading is in the
  // state; the sideslip's error is what remains).
  Eigen::Matrix2d basis;
  basis.col(0) = u;
  basis.col(1) = Eigen::Vector2d(u.y(), -u.x());
  const double along = std::pow(options_.airspeed_sigma_mps, 2);
  const double across = std::pow(std::max(a, 1.0) * DegToRad(options_.sideslip_sigma_deg), 2);
  const Eigen::Matrix2d r = basis * Eigen::Vector2d(along, across).asDiagonal() * basis.transpose();
  // Innovation: measured (zero) minus predicted (v - w - a u).
  const Eigen::Vector2d y = -(predicted_air - a * u);
  // No gate: after a turn with no overlap the velocity can have changed by more than any
  // sensible gate allows, and the anemometer is what tells the filter so.
  return s.Update<2>(y, h, r, 0);
}

UpdateOutcome NavigationFilter::UpdateMotion(const GroundMotion& motion) {
  State& s = *s_;
  if (!s.initialized || !motion.displacement_level_m.allFinite() ||
      !motion.covariance.allFinite()) {
    return UpdateOutcome::kUnavailable;
  }
  // z = exp(-scale) * LevelFromEn(psi_clone) * (p - p_clone),  psi - psi_clone.
  const Eigen::Vector2d delta = s.x.segment<2>(kPe) - s.x.segment<2>(kCe);
  const double k = std::exp(-s.x(kScale));
  const Eigen::Matrix2d a = LevelFromEn(s.x(kCpsi));
  const Eigen::Vector2d predicted = k * a * delta;
  Eigen::Matrix<double, 3, kStateSize> h = Eigen::Matrix<double, 3, kStateSize>::Zero();
  h.block<2, 2>(0, kPe) = k * a;
  h.block<2, 2>(0, kCe) = -k * a;
  h.block<2, 1>(0, kCpsi) = k * LevelFromEnDerivative(s.x(kCpsi)) * delta;
  h.block<2, 1>(0, kScale) = -predicted;
  h(2, kPsi) = 1;
  h(2, kCpsi) = -1;
  Eigen::Vector3d y;
  y.head<2>() = motion.displacement_level_m - predicted;
  y(2) = WrapRad(DegToRad(motion.heading_change_deg) - (s.x(kPsi) - s.x(kCpsi)));
  const UpdateOutcome out = s.Update<3>(y, h, motion.covariance, options_.gate_chi2_motion);
  if (out == UpdateOutcome::kApplied) {
    s.last_fix_t = s.t;
  }
  return out;
}

UpdateOutcome NavigationFilter::UpdatePosition(MissionTime t, const Eigen::Vector2d& position_en_m,
                                               const Eigen::Matrix2d& covariance) {
  State& s = *s_;
  if (!s.initialized || !position_en_m.allFinite() || !covariance.allFinite()) {
    return UpdateOutcome::kUnavailable;
  }
  Predict(t);
  Eigen::Matrix<double, 2, kStateSize> h = Eigen::Matrix<double, 2, kStateSize>::Zero();
  h(0, kPe) = h(1, kPn) = 1;
  const UpdateOutcome out =
      s.Update<2>(position_en_m - s.x.segment<2>(kPe), h, covariance, options_.gate_chi2_2dof);
  if (out == UpdateOutcome::kApplied) s.last_fix_t = s.t;
  return out;
}

void NavigationFilter::CloneKeyframe() {
  State& s = *s_;
  if (!s.initialized) return;
  s.x(kCe) = s.x(kPe);
  s.x(kCn) = s.x(kPn);
  s.x(kCpsi) = s.x(kPsi);
  // The clone rows and columns become copies of the states they copy.
  const std::array<std::pair<int, int>, 3> pairs = {{{kCe, kPe}, {kCn, kPn}, {kCpsi, kPsi}}};
  for (const auto& [c, o] : pairs) {
    s.p.row(c) = s.p.row(o);
    s.p.col(c) = s.p.col(o);
  }
  for (const auto& [c, o] : pairs) {
    for (const auto& [c2, o2] : pairs) s.p(c, c2) = s.p(o, o2);
  }
}

NavigationFilter::RelativeMotion NavigationFilter::MotionSinceKeyframe() const {
  const State& s = *s_;
  RelativeMotion m;
  const Eigen::Vector2d delta = s.x.segment<2>(kPe) - s.x.segment<2>(kCe);
  const Eigen::Matrix2d a = LevelFromEn(s.x(kCpsi));
  m.displacement_level_m = a * delta;
  m.heading_change_deg = WrapDeg180(RadToDeg(s.x(kPsi) - s.x(kCpsi)));
  Eigen::Matrix<double, 3, kStateSize> j = Eigen::Matrix<double, 3, kStateSize>::Zero();
  j.block<2, 2>(0, kPe) = a;
  j.block<2, 2>(0, kCe) = -a;
  j.block<2, 1>(0, kCpsi) = LevelFromEnDerivative(s.x(kCpsi)) * delta;
  j(2, kPsi) = 1;
  j(2, kCpsi) = -1;
  m.covariance = j * s.p * j.transpose();
  m.covariance = 0.5 * (m.covariance + m.covariance.transpose());
  // A floor keeps a degenerate (zero-time) interval invertible for the smoother.
  m.covariance += Eigen::Vector3d(1e-4, 1e-4, 1e-8).asDiagonal().toDenseMatrix();
  return m;
}

void NavigationFilter::SetHeading(double keyframe_heading_deg, double heading_deg,
                                  double sigma_deg) {
  State& s = *s_;
  if (!s.initialized) return;
  s.x(kCpsi) = DegToRad(WrapDeg180(keyframe_heading_deg));
  s.x(kPsi) = DegToRad(WrapDeg180(heading_deg));
  for (int i = 0; i < kStateSize; ++i) {
    if (i != kPsi && i != kCpsi) {
      s.p(kPsi, i) = s.p(i, kPsi) = 0;
      s.p(kCpsi, i) = s.p(i, kCpsi) = 0;
    }
  }
  const double v = std::pow(DegToRad(sigma_deg), 2);
  // Both carry the same absolute uncertainty; their difference is known much better.
  s.p(kCpsi, kCpsi) = v;
  s.p(kPsi, kPsi) = v + std::pow(DegToRad(1.0), 2);
  s.p(kPsi, kCpsi) = s.p(kCpsi, kPsi) = v;
}

void NavigationFilter::ApplyCorrection(const Eigen::Vector2d& delta_en_m,
                                       double delta_heading_deg) {
  State& s = *s_;
  if (!s.initialized || !delta_en_m.allFinite() || !std::isfinite(delta_heading_deg)) return;
  s.x.segment<2>(kPe) += delta_en_m;
  s.x.segment<2>(kCe) += delta_en_m;
  s.x(kPsi) = WrapRad(s.x(kPsi) + DegToRad(delta_heading_deg));
  s.x(kCpsi) = WrapRad(s.x(kCpsi) + DegToRad(delta_heading_deg));
}

void NavigationFilter::SetScale(double scale, double sigma) {
  State& s = *s_;
  if (!s.initialized || !(scale > 0) || !(sigma > 0)) return;
  s.x(kScale) = std::log(scale);
  for (int i = 0; i < kStateSize; ++i) {
    if (i != kScale) s.p(kScale, i) = s.p(i, kScale) = 0;
  }
  s.p(kScale, kScale) = sigma * sigma;
}

NavigationSolution NavigationFilter::Solution() const {
  const State& s = *s_;
  NavigationSolution out;
  out.t = s.t;
  out.position_enu_m = s.x.segment<3>(kPe);
  out.position = frame_.ToGeo(out.position_enu_m);
  out.velocity_enu_mps = s.x.segment<3>(kVe);
  out.wind_en_mps = s.x.segment<2>(kWe);
  out.heading_deg = WrapDeg360(RadToDeg(s.x(kPsi)));
  out.ibme_scale = std::exp(s.x(kScale));
  for (int i = 0; i < 3; ++i) {
    out.position_sigma_m(i) = std::sqrt(std::max(0.0, s.p(kPe + i, kPe + i)));
    out.velocity_sigma_mps(i) = std::sqrt(std::max(0.0, s.p(kVe + i, kVe + i)));
  }
  out.wind_sigma_mps = Eigen::Vector2d(std::sqrt(std::max(0.0, s.p(kWe, kWe))),
                                       std::sqrt(std::max(0.0, s.p(kWn, kWn))));
  out.heading_sigma_deg = RadToDeg(std::sqrt(std::max(0.0, s.p(kPsi, kPsi))));
  out.ibme_scale_sigma = out.ibme_scale * std::sqrt(std::max(0.0, s.p(kScale, kScale)));
  out.seconds_since_tracked = s.ever_fixed ? std::max(0.0, s.t - s.last_fix_t) : s.t;
  const double horizontal_sigma = out.position_sigma_m.head<2>().norm();
  if (!s.initialized || !s.ever_fixed || horizontal_sigma > options_.lost_position_sigma_m) {
    out.status = NavigationStatus::kLost;
  } else if (out.seconds_since_tracked <= options_.tracked_timeout_s) {
    out.status = NavigationStatus::kTracked;
  } else {
    out.status = NavigationStatus::kCoasting;
  }
  return out;
}

}  // namespace aeroasis
