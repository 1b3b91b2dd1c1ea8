#include "aeroasis/perception/motion_estimation.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <vector>

#include "ceres_solver.hpp"

namespace aeroasis {

const ParameterTable<MotionEstimationOptions>& MotionEstimationOptions::Parameters() {
  static const ParameterTable<MotionEstimationOptions> table({
      {"pixel_sigma_px", &MotionEstimationOptions::pixel_sigma_px, ParameterRange::Open(0, 100),
       "px", "keypoint localisation noise: the floor under the fit's residual spread"},
      {"estimate_tilt",
       &MotionEstimationOptions::estimate_tilt,
       {},
       "",
       "estimate the camera tilts from the images (false: take pitch and roll as exact)"},
      {"tilt_prior_sigma_deg", &MotionEstimationOptions::tilt_prior_sigma_deg,
       ParameterRange::Open(0, 45), "deg", "one-sigma error of the given pitch and roll"},
      {"height_sigma_fraction", &MotionEstimationOptions::height_sigma_fraction,
       ParameterRange::ClosedOpen(0, 1), "", "one-sigma relative error of the height above ground"},
      {"model_sigma_fraction", &MotionEstimationOptions::model_sigma_fraction,
       ParameterRange::ClosedOpen(0, 1), "",
       "relative error the ground-plane model adds, of the displacement"},
      {"max_points", &MotionEstimationOptions::max_points, ParameterRange::AtLeast(4), "",
       "correspondences used for the fit (evenly subsampled beyond)"},
      {"min_ray_depression_deg", &MotionEstimationOptions::min_ray_depression_deg,
       ParameterRange::Open(0, 90), "deg", "flatter rays below the horizon are dropped"},
      {"huber_px", &MotionEstimationOptions::huber_px, ParameterRange::Above(0), "px",
       "reprojection errors beyond this count linearly (Huber)"},
      {"max_iterations", &MotionEstimationOptions::max_iterations, ParameterRange::Closed(1, 1000),
       "", "of the fit"},
  });
  return table;
}

Status MotionEstimationOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

Eigen::Matrix2d EnFromLevel(double heading_deg) {
  const double s = std::sin(DegToRad(heading_deg));
  const double c = std::cos(DegToRad(heading_deg));
  Eigen::Matrix2d m;
  // Columns: forward = (sin, cos) and left = (-cos, sin) in (east, north).
  m << s, -c, c, s;
  return m;
}

Eigen::Vector2d GroundMotion::DisplacementEn(double heading_a_deg) const {
  return EnFromLevel(heading_a_deg) * displacement_level_m;
}

std::optional<Eigen::Vector2d> GroundRayAtUnitHeight(const ViewGeometry& view,
                                                     const Eigen::Vector2d& pixel,
                                                     double min_depression_deg) {
  const CameraIntrinsics& k = view.intrinsics;
  const Eigen::Vector3d ray_camera((pixel.x() - k.cx_px) / k.fx_px, (pixel.y() - k.cy_px) / k.fy_px,
                                   1.0);
  // The level frame is ENU for a vehicle heading east: x forward, y left, z up.
  const Eigen::Matrix3d level_from_body =
      RotationEnuFromBody(Attitude{90.0, view.pitch_deg, view.roll_deg});
  const Eigen::Vector3d r = level_from_body * view.rotation_body_from_camera * ray_camera;
  const double depression = std::atan2(-r.z(), r.head<2>().norm());
  if (depression < DegToRad(min_depression_deg)) return std::nullopt;
  return r.head<2>() / -r.z();
}

namespace {

// Level-from-body rotation for a pitch and roll in radians: RotationEnuFromBody with the heading
// along the level frame's x axis (see pose.cpp), written out so that Ceres can differentiate it.
template <class T>
Eigen::Matrix<T, 3, 3> LevelFromBody(const T& pitch_rad, const T& roll_rad) {
  using std::cos;
  using std::sin;
  const T cp = cos(-pitch_rad);
  const T sp = sin(-pitch_rad);
  const T cr = cos(roll_rad);
  const T sr = sin(roll_rad);
  Eigen::Matrix<T, 3, 3> ry;
  ry << cp, T(0), sp, T(0), T(1), T(0), -sp, T(0), cp;
  Eigen::Matrix<T, 3, 3> rx;
  rx << T(1), T(0), T(0), T(0), cr, -sr, T(0), sr, cr;
  return ry * rx;
}

// Reprojection of one correspondence: frame a's pixel ray meets the ground (unit height below a),
// the point is seen from frame b (moved by d, turned by dpsi, at height exp(rho)) and projected
// through b's camera. Residual: pixels of b over the keypoint noise.
struct ReprojectionError {
  Eigen::Vector3d ray_body_a;        // camera ray of the pixel in a, body FLU axes
  Eigen::Matrix3d camera_from_body;  // of frame b
  CameraIntrinsics k_b;
  Eigen::Vector2d observed_b;
  double inv_sigma;

  template <class T>
  bool operator()(const T* tilt_a, const T* tilt_b, const T* dpsi, const T* d, const T* rho,
                  T* residual) const {
    using std::cos;
    using std::exp;
    using std::sin;
    const Eigen::Matrix<T, 3, 1> r = LevelFromBody(tilt_a[0], tilt_a[1]) * ray_body_a.cast<T>();
    if (!(r.z() < T(-1e-6))) return false;  // above the horizon: not a ground point
    const T gx = r.x() / -r.z();
    const T gy = r.y() / -r.z();
    // From camera b to the ground point, in a's level axes; then turned into b's level axes.
    const T vx = gx - d[0];
    const T vy = gy - d[1];
    const T vz = -exp(rho[0]);
    const T c = cos(dpsi[0]);
    const T s = sin(dpsi[0]);
    const Eigen::Matrix<T, 3, 1> v_level_b(c * vx - s * vy, s * vx + c * vy, vz);
    const Eigen::Matrix<T, 3, 1> v_camera =
        camera_from_body.cast<T>() * (LevelFromBody(tilt_b[0], tilt_b[1]).transpose() * v_level_b);
    if (!(v_camera.z() > T(1e-9))) return false;  // behind camera b
    residual[0] =
        (T(k_b.fx_px) * v_camera.x() / v_camera.z() + T(k_b.cx_px) - observed_b.x()) * inv_sigma;
    residual[1] =
        (T(k_b.fy_px) * v_camera.y() / v_camera.z() + T(k_b.cy_px) - observed_b.y()) * inv_sigma;
    return true;
  }
};

// A Gaussian prior on a two-parameter block.
struct TiltPrior {
  Eigen::Vector2d mean_rad;
  double inv_sigma;
  template <class T>
  bool operator()(const T* tilt, T* residual) const {
    residual[0] = (tilt[0] - T(mean_rad.x())) * inv_sigma;
    residual[1] = (tilt[1] - T(mean_rad.y())) * inv_sigma;
    return true;
  }
};

struct SimilarityFit {
  double c_re = 1;
  double c_im = 0;
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  Eigen::Matrix4d cov = Eigen::Matrix4d::Identity();  // of (t, c_re, c_im)
  double rms = 0;                                     // unit-height residual
};

// Closed-form least squares na ~ c nb + t with c = s e^{i phi} (complex-number form of Umeyama's
// method); nullopt when the source points collapse.
std::optional<SimilarityFit> FitSimilarity(const std::vector<Eigen::Vector2d>& na,
                                           const std::vector<Eigen::Vector2d>& nb,
                                           double noise_floor_var) {
  const auto n = static_cast<int>(na.size());
  Eigen::Vector2d mean_a = Eigen::Vector2d::Zero();
  Eigen::Vector2d mean_b = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    mean_a += na[i];
    mean_b += nb[i];
  }
  mean_a /= n;
  mean_b /= n;
  double re = 0;
  double im = 0;
  double spread_b = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = na[i] - mean_a;
    const Eigen::Vector2d b = nb[i] - mean_b;
    re += a.x() * b.x() + a.y() * b.y();  // a * conj(b), points as complex numbers
    im += a.y() * b.x() - a.x() * b.y();
    spread_b += b.squaredNorm();
  }
  if (spread_b < 1e-10) return std::nullopt;
  SimilarityFit f;
  f.c_re = re / spread_b;
  f.c_im = im / spread_b;
  f.t = Eigen::Vector2d(mean_a.x() - (f.c_re * mean_b.x() - f.c_im * mean_b.y()),
                        mean_a.y() - (f.c_im * mean_b.x() + f.c_re * mean_b.y()));
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  double rss = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d& b = nb[i];
    Eigen::Matrix<double, 2, 4> j;
    j << 1, 0, b.x(), -b.y(), 0, 1, b.y(), b.x();
    normal += j.transpose() * j;
    const Eigen::Vector2d predicted(f.c_re * b.x() - f.c_im * b.y() + f.t.x(),
                                    f.c_im * b.x() + f.c_re * b.y() + f.t.y());
    rss += (na[i] - predicted).squaredNorm();
  }
  const double residual_var = n > 2 ? rss / (2.0 * n - 4.0) : rss;
  f.cov = std::max(residual_var, noise_floor_var) * normal.inverse();
  f.rms = std::sqrt(rss / n);
  return f;
}

}  // namespace

Result<GroundMotion> EstimateGroundMotion(const Registration& registration,
                                          const ViewGeometry& view_a, const ViewGeometry& view_b,
                                          double height_a_m,
                                          const MotionEstimationOptions& options) {
  if (auto valid = options.Validate(); !valid) return tl::unexpected(valid.error());
  if (!registration.accepted()) {
    return Fail(
        fmt::format("motion estimation: the registration was rejected ({})", registration.reason));
  }
  if (!(std::isfinite(height_a_m) && height_a_m > 0)) {
    return Fail(fmt::format(
        "motion estimation: height above ground: expected a positive number of metres, got {}",
        height_a_m));
  }
  for (const ViewGeometry* v : {&view_a, &view_b}) {
    const CameraIntrinsics& k = v->intrinsics;
    if (!(k.fx_px > 0 && k.fy_px > 0 && std::isfinite(k.cx_px) && std::isfinite(k.cy_px))) {
      return Fail(fmt::format(
          "motion estimation: intrinsics: expected positive focal lengths, got fx {} fy {}",
          k.fx_px, k.fy_px));
    }
  }
  const std::size_t n_all = registration.points_a.size();
  assert(n_all == registration.points_b.size());
  const std::size_t stride =
      std::max<std::size_t>(1, (n_all + options.max_points - 1) / options.max_points);

  // Unit-height ground intercepts under the prior tilts, for the closed-form start.
  std::vector<Eigen::Vector2d> na;
  std::vector<Eigen::Vector2d> nb;
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < n_all; i += stride) {
    const auto ga =
        GroundRayAtUnitHeight(view_a, registration.points_a[i], options.min_ray_depression_deg);
    const auto gb =
        GroundRayAtUnitHeight(view_b, registration.points_b[i], options.min_ray_depression_deg);
    if (!ga || !gb) continue;
    na.push_back(*ga);
    nb.push_back(*gb);
    used.push_back(i);
  }
  const auto n = static_cast<int>(na.size());
  if (n < 8) {
    return Fail(fmt::format(
        "motion estimation: only {} of {} correspondences have rays below the horizon on both "
        "frames (need 8)",
        n, n_all));
  }
  const double focal = 0.5 * (view_a.intrinsics.fx_px + view_a.intrinsics.fy_px);
  const auto similarity = FitSimilarity(na, nb, std::pow(options.pixel_sigma_px / focal, 2));
  if (!similarity) {
    return Fail("motion estimation: the correspondences collapse to one point on the ground");
  }

  // The full fit: tilts, heading change, displacement, log height ratio.
  const double tilt_sigma = DegToRad(options.tilt_prior_sigma_deg);
  const Eigen::Vector2d prior_a(DegToRad(view_a.pitch_deg), DegToRad(view_a.roll_deg));
  const Eigen::Vector2d prior_b(DegToRad(view_b.pitch_deg), DegToRad(view_b.roll_deg));
  double tilt_a[2] = {prior_a.x(), prior_a.y()};
  double tilt_b[2] = {prior_b.x(), prior_b.y()};
  double dpsi = -std::atan2(similarity->c_im, similarity->c_re);
  double d[2] = {similarity->t.x(), similarity->t.y()};
  double rho =
      0.5 * std::log(similarity->c_re * similarity->c_re + similarity->c_im * similarity->c_im);

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss huber(options.huber_px / options.pixel_sigma_px);
  const Eigen::Matrix3d camera_from_body_b = view_b.rotation_body_from_camera.transpose();
  for (std::size_t i : used) {
    const Eigen::Vector2d& pa = registration.points_a[i];
    const CameraIntrinsics& ka = view_a.intrinsics;
    const Eigen::Vector3d ray_camera((pa.x() - ka.cx_px) / ka.fx_px, (pa.y() - ka.cy_px) / ka.fy_px,
                                     1.0);
    auto* cost =
        new ceres::AutoDiffCostFunction<ReprojectionError, 2, 2, 2, 1, 2, 1>(new ReprojectionError{
            view_a.rotation_body_from_camera * ray_camera, camera_from_body_b, view_b.intrinsics,
            registration.points_b[i], 1.0 / options.pixel_sigma_px});
    problem.AddResidualBlock(cost, &huber, tilt_a, tilt_b, &dpsi, d, &rho);
  }
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<TiltPrior, 2, 2>(new TiltPrior{prior_a, 1.0 / tilt_sigma}),
      nullptr, tilt_a);
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<TiltPrior, 2, 2>(new TiltPrior{prior_b, 1.0 / tilt_sigma}),
      nullptr, tilt_b);
  if (!options.estimate_tilt) {
    problem.SetParameterBlockConstant(tilt_a);
    problem.SetParameterBlockConstant(tilt_b);
  }
  const ceres::Solver::Options solver_options =
      perception_internal::QuietSolverOptions(ceres::DENSE_QR, options.max_iterations);
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);

  GroundMotion m;
  m.height_a_m = height_a_m;
  m.points = n;
  const double ratio = std::exp(rho);
  const bool plausible = summary.IsSolutionUsable() && std::isfinite(ratio) && ratio > 0.5 &&
                         ratio < 2.0 && std::abs(tilt_a[0]) < DegToRad(60) &&
                         std::abs(tilt_a[1]) < DegToRad(60) && std::abs(tilt_b[0]) < DegToRad(60) &&
                         std::abs(tilt_b[1]) < DegToRad(60);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  bool have_cov = false;
  if (plausible) {
    // Covariance of (d, dpsi) from the Gauss-Newton information at the solution, with the noise
    // level taken from the fit itself when it is worse than the keypoint noise (parallax, lens
    // distortion: the reduced chi-square).
    ceres::Problem::EvaluateOptions eval;
    std::vector<double*> blocks = {tilt_a, tilt_b, &dpsi, d, &rho};
    eval.parameter_blocks = blocks;
    double cost_value = 0;
    std::vector<double> residuals;
    ceres::CRSMatrix jac;
    problem.Evaluate(eval, &cost_value, &residuals, nullptr, &jac);
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(jac.num_rows, jac.num_cols);
    for (int r = 0; r < jac.num_rows; ++r) {
      for (int idx = jac.rows[r]; idx < jac.rows[r + 1]; ++idx)
        j(r, jac.cols[idx]) = jac.values[idx];
    }
    double rss_px = 0;
    for (int r = 0; r < 2 * n && r < static_cast<int>(residuals.size()); ++r) {
      rss_px += residuals[r] * residuals[r];
    }
    rss_px *= options.pixel_sigma_px * options.pixel_sigma_px;
    m.residual_rms_px = std::sqrt(rss_px / n);
    const double dof = std::max(1.0, 2.0 * n - 8.0);
    const double chi2 = rss_px / (options.pixel_sigma_px * options.pixel_sigma_px) / dof;
    Eigen::MatrixXd info = j.transpose() * j;
    if (!options.estimate_tilt) {
      // Constant blocks have zero columns; keep the information matrix invertible.
      info.topLeftCorner<4, 4>() = Eigen::Matrix4d::Identity();
    }
    const Eigen::MatrixXd full = info.inverse() * std::max(1.0, chi2);
    // Columns: tilt_a 0-1, tilt_b 2-3, dpsi 4, d 5-6, rho 7.
    const std::array<int, 3> idx = {5, 6, 4};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cov(r, c) = full(idx[r], idx[c]);
    cov.topLeftCorner<2, 2>() *= height_a_m * height_a_m;
    cov.block<2, 1>(0, 2) *= height_a_m;
    cov.block<1, 2>(2, 0) *= height_a_m;
    have_cov = cov.allFinite() && cov.diagonal().minCoeff() > 0;
  }
  if (plausible && have_cov) {
    m.tilt_estimated = options.estimate_tilt;
    m.displacement_level_m = height_a_m * Eigen::Vector2d(d[0], d[1]);
    m.heading_change_deg = WrapDeg180(RadToDeg(dpsi));
    m.height_ratio = ratio;
    m.pitch_a_deg = RadToDeg(tilt_a[0]);
    m.roll_a_deg = RadToDeg(tilt_a[1]);
    m.pitch_b_deg = RadToDeg(tilt_b[0]);
    m.roll_b_deg = RadToDeg(tilt_b[1]);
    if (!options.estimate_tilt) {
      // Fixed tilts are not exact: their error moves each frame's ground intercepts.
      const double hb = height_a_m * ratio;
      cov.topLeftCorner<2, 2>() += Eigen::Matrix2d::Identity() *
                                   (height_a_m * height_a_m + hb * hb) * tilt_sigma * tilt_sigma;
    }
  } else {
    // The full fit failed or wandered off: the similarity under the prior tilts is still a
    // measurement, with the tilt error in its covariance.
    const SimilarityFit& f = *similarity;
    const double c_norm_sq = f.c_re * f.c_re + f.c_im * f.c_im;
    m.displacement_level_m = height_a_m * f.t;
    m.heading_change_deg = WrapDeg180(-RadToDeg(std::atan2(f.c_im, f.c_re)));
    m.height_ratio = std::sqrt(c_norm_sq);
    m.pitch_a_deg = view_a.pitch_deg;
    m.roll_a_deg = view_a.roll_deg;
    m.pitch_b_deg = view_b.pitch_deg;
    m.roll_b_deg = view_b.roll_deg;
    m.residual_rms_px = f.rms * focal;
    Eigen::Matrix<double, 3, 4> jd = Eigen::Matrix<double, 3, 4>::Zero();
    jd(0, 0) = height_a_m;
    jd(1, 1) = height_a_m;
    jd(2, 2) = f.c_im / c_norm_sq;
    jd(2, 3) = -f.c_re / c_norm_sq;
    cov = jd * f.cov * jd.transpose();
    const double hb = height_a_m * m.height_ratio;
    cov.topLeftCorner<2, 2>() +=
        Eigen::Matrix2d::Identity() * (height_a_m * height_a_m + hb * hb) * tilt_sigma * tilt_sigma;
    cov(2, 2) += tilt_sigma * tilt_sigma;
  }
  // Errors the fit cannot see: the altimeter's scale and the ground not being a plane.
  const Eigen::Vector2d& dm = m.displacement_level_m;
  cov.topLeftCorner<2, 2>() +=
      dm * dm.transpose() * std::pow(options.height_sigma_fraction, 2) +
      Eigen::Matrix2d::Identity() * dm.squaredNorm() * std::pow(options.model_sigma_fraction, 2);
  m.covariance = cov;
  return m;
}

}  // namespace aeroasis
