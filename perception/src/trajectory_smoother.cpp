#include "aeroasis/perception/trajectory_smoother.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <deque>

#include "aeroasis/core/pose.hpp"
#include "ceres_solver.hpp"

namespace aeroasis {

const char* RelativeKindName(RelativeKind kind) {
  switch (kind) {
    case RelativeKind::kImageMotion:
      return "image-motion";
    case RelativeKind::kLoopClosure:
      return "loop-closure";
    case RelativeKind::kDeadReckoning:
      return "dead-reckoning";
  }
  return "unknown";
}

const char* SmootherTerminationName(SmootherTermination termination) {
  switch (termination) {
    case SmootherTermination::kNotRun:
      return "not-run";
    case SmootherTermination::kConverged:
      return "converged";
    case SmootherTermination::kBudget:
      return "budget";
    case SmootherTermination::kFailed:
      return "failed";
  }
  return "unknown";
}

const ParameterTable<SmootherOptions>& SmootherOptions::Parameters() {
  static const ParameterTable<SmootherOptions> table({
      {"window_keyframes", &SmootherOptions::window_keyframes, ParameterRange::Closed(2, 10000), "",
       "keyframes kept as variables"},
      {"max_iterations", &SmootherOptions::max_iterations, ParameterRange::Closed(1, 10000), "",
       "per solve"},
      {"max_solver_time_s", &SmootherOptions::max_solver_time_s, ParameterRange::OpenClosed(0, 60),
       "s", "wall-clock limit per solve",
       "none: each solve stops at max_iterations, so a run is reproducible at any load"},
      {"motion_huber_sigma", &SmootherOptions::motion_huber_sigma, ParameterRange::Above(0),
       "sigma", "robust loss scale of consecutive IBME factors"},
      {"loop_closure_huber_sigma", &SmootherOptions::loop_closure_huber_sigma,
       ParameterRange::Above(0), "sigma", "robust loss scale of loop closures"},
      {"heading_huber_sigma", &SmootherOptions::heading_huber_sigma, ParameterRange::Above(0),
       "sigma", "robust loss scale of compass headings"},
  });
  return table;
}

Status SmootherOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

namespace {

// Wraps an angle (radians) to [-pi, pi); differentiable almost everywhere for Ceres' jets.
template <class T>
T WrapPi(const T& angle) {
  using std::floor;
  const double two_pi = 2.0 * kPi;
  return angle - T(two_pi) * floor((angle + T(kPi)) / T(two_pi));
}

// Heading h (radians clockwise from north): rotation taking (east, north) vectors to the level
// frame (forward, left), the transpose of EnFromLevel.
template <class T>
Eigen::Matrix<T, 2, 1> LevelFromEn(const T& heading_rad, const Eigen::Matrix<T, 2, 1>& v) {
  using std::cos;
  using std::sin;
  const T s = sin(heading_rad);
  const T c = cos(heading_rad);
  // forward = (s, c), left = (-c, s).
  return Eigen::Matrix<T, 2, 1>(s * v.x() + c * v.y(), -c * v.x() + s * v.y());
}

struct RelativeResidual {
  Eigen::Vector2d displacement_level_m;
  double heading_change_rad;
  Eigen::Matrix3d sqrt_information;
  bool scaled;  // IBME factors are multiplied by the shared scale

  template <class T>
  bool operator()(const T* pos_a, const T* head_a, const T* pos_b, const T* head_b,
                  const T* log_scale, T* residual) const {
    using std::exp;
    const Eigen::Matrix<T, 2, 1> delta(pos_b[0] - pos_a[0], pos_b[1] - pos_a[1]);
    Eigen::Matrix<T, 2, 1> predicted = LevelFromEn(head_a[0], delta);
    if (scaled) predicted *= exp(-log_scale[0]);
    Eigen::Matrix<T, 3, 1> e;
    e(0) = predicted.x() - T(displacement_level_m.x());
    e(1) = predicted.y() - T(displacement_level_m.y());
    e(2) = WrapPi(head_b[0] - head_a[0] - T(heading_change_rad));
    const Eigen::Matrix<T, 3, 1> r = sqrt_information.cast<T>() * e;
    for (int i = 0; i < 3; ++i) residual[i] = r(i);
    return true;
  }
};

struct PositionPriorResidual {
  Eigen::Vector2d mean;
  Eigen::Matrix2d sqrt_information;
  template <class T>
  bool operator()(const T* pos, T* residual) const {
    const Eigen::Matrix<T, 2, 1> e(pos[0] - T(mean.x()), pos[1] - T(mean.y()));
    const Eigen::Matrix<T, 2, 1> r = sqrt_information.cast<T>() * e;
    residual[0] = r(0);
    residual[1] = r(1);
    return true;
  }
};

struct ScalarPriorResidual {
  double mean;
  double inv_sigma;
  bool angle;
  template <class T>
  bool operator()(const T* x, T* residual) const {
    const T e = x[0] - T(mean);
    residual[0] = (angle ? WrapPi(e) : e) * T(inv_sigma);
    return true;
  }
};

// Square root of the information (inverse covariance): the upper factor U with U^T U = C^-1.
template <int N>
Eigen::Matrix<double, N, N> SqrtInformation(const Eigen::Matrix<double, N, N>& cov) {
  const Eigen::Matrix<double, N, N> info = cov.inverse();
  const Eigen::LLT<Eigen::Matrix<double, N, N>> llt(info);
  return llt.matrixU();
}

}  // namespace

struct TrajectorySmoother::Impl {
  struct Keyframe {
    int id = 0;
    MissionTime t = 0;
    double position[2] = {0, 0};
    double heading_rad = 0;
  };
  struct Relative {
    int from = 0;
    int to = 0;
    Eigen::Vector2d displacement = Eigen::Vector2d::Zero();
    double heading_change_rad = 0;
    Eigen::Matrix3d sqrt_information = Eigen::Matrix3d::Identity();
    RelativeKind kind = RelativeKind::kImageMotion;
  };
  struct PositionPrior {
    int id = 0;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    Eigen::Matrix2d sqrt_information = Eigen::Matrix2d::Identity();
  };
  struct HeadingPrior {
    int id = 0;
    double mean_rad = 0;
    double inv_sigma = 1;
  };

  std::deque<Keyframe> window;        // ids ascending, contiguous
  std::vector<Pose2D> all_estimates;  // by id: every keyframe ever added
  std::vector<Relative> relatives;
  std::vector<PositionPrior> position_priors;
  std::vector<HeadingPrior> heading_priors;
  double log_scale = 0;
  double scale_prior_mean = 0;
  double scale_prior_inv_sigma = 1.0 / 0.05;
  bool dropped_any = false;

  Keyframe* Find(int id) {
    if (window.empty() || id < window.front().id || id > window.back().id) return nullptr;
    return &window[static_cast<std::size_t>(id - window.front().id)];
  }
  const Keyframe* Find(int id) const { return const_cast<Impl*>(this)->Find(id); }
  void Store(const Keyframe& k) {
    all_estimates[static_cast<std::size_t>(k.id)] =
        Pose2D{Eigen::Vector2d(k.position[0], k.position[1]), WrapDeg360(RadToDeg(k.heading_rad))};
  }
  void DropOldest() {
    const int id = window.front().id;
    Store(window.front());
    window.pop_front();
    dropped_any = true;
    const auto touches = [id](const Relative& r) { return r.from == id || r.to == id; };
    relatives.erase(std::remove_if(relatives.begin(), relatives.end(), touches), relatives.end());
    position_priors.erase(std::remove_if(position_priors.begin(), position_priors.end(),
                                         [id](const PositionPrior& p) { return p.id == id; }),
                          position_priors.end());
    heading_priors.erase(std::remove_if(heading_priors.begin(), heading_priors.end(),
                                        [id](const HeadingPrior& p) { return p.id == id; }),
                         heading_priors.end());
  }
};

TrajectorySmoother::TrajectorySmoother(SmootherOptions options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  assert(options_.Validate());
}
TrajectorySmoother::~TrajectorySmoother() = default;
TrajectorySmoother::TrajectorySmoother(TrajectorySmoother&&) noexcept = default;
TrajectorySmoother& TrajectorySmoother::operator=(TrajectorySmoother&&) noexcept = default;

int TrajectorySmoother::AddKeyframe(MissionTime t, const Pose2D& initial) {
  Impl::Keyframe k;
  k.id = static_cast<int>(impl_->all_estimates.size());
  k.t = t;
  k.position[0] = initial.position_en_m.x();
  k.position[1] = initial.position_en_m.y();
  k.heading_rad = DegToRad(initial.heading_deg);
  impl_->all_estimates.push_back(initial);
  impl_->window.push_back(k);
  while (static_cast<int>(impl_->window.size()) > options_.window_keyframes) impl_->DropOldest();
  return k.id;
}

bool TrajectorySmoother::AddPositionPrior(int id, const Eigen::Vector2d& position_en_m,
                                          const Eigen::Matrix2d& cov) {
  if (!impl_->Find(id) || !cov.allFinite() || cov.determinant() <= 0) return false;
  impl_->position_priors.push_back({id, position_en_m, SqrtInformation<2>(cov)});
  return true;
}

bool TrajectorySmoother::AddHeadingPrior(int id, double heading_deg, double sigma_deg) {
  if (!impl_->Find(id) || !(sigma_deg > 0) || !std::isfinite(heading_deg)) return false;
  impl_->heading_priors.push_back({id, DegToRad(heading_deg), 1.0 / DegToRad(sigma_deg)});
  return true;
}

bool TrajectorySmoother::AddRelative(int from, int to, const Eigen::Vector2d& displacement_level_m,
                                     double heading_change_deg, const Eigen::Matrix3d& covariance,
                                     RelativeKind kind) {
  if (from == to || !impl_->Find(from) || !impl_->Find(to)) return false;
  if (!covariance.allFinite() || !displacement_level_m.allFinite() ||
      covariance.determinant() <= 0) {
    return false;
  }
  Impl::Relative r;
  r.from = from;
  r.to = to;
  r.displacement = displacement_level_m;
  r.heading_change_rad = DegToRad(heading_change_deg);
  r.sqrt_information = SqrtInformation<3>(covariance);
  r.kind = kind;
  if (!r.sqrt_information.allFinite()) return false;
  // Dead reckoning given again between the same keyframes replaces what was given before (the
  // navigator widens a gap's covariance once it learns the gap was further off than it said).
  if (kind == RelativeKind::kDeadReckoning) {
    for (Impl::Relative& old : impl_->relatives) {
      if (old.from == from && old.to == to && old.kind == kind) {
        old = r;
        return true;
      }
    }
  }
  impl_->relatives.push_back(r);
  return true;
}

void TrajectorySmoother::SetScalePrior(double log_scale, double sigma) {
  assert(std::isfinite(log_scale) && sigma > 0);
  impl_->scale_prior_mean = log_scale;
  impl_->scale_prior_inv_sigma = 1.0 / sigma;
  if (impl_->window.size() <= 1) impl_->log_scale = log_scale;
}

SmootherSummary TrajectorySmoother::Solve() {
  SmootherSummary out;
  Impl& m = *impl_;
  out.keyframes = static_cast<int>(m.window.size());
  if (m.window.size() < 2) {
    out.message = "fewer than two keyframes";
    return out;
  }
  const auto start = std::chrono::steady_clock::now();
  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  // Problem takes ownership of the cost and loss functions it is given.
  bool any_position_prior = false;
  bool any_heading_prior = false;
  bool any_scaled = false;
  for (const auto& r : m.relatives) {
    Impl::Keyframe* a = m.Find(r.from);
    Impl::Keyframe* b = m.Find(r.to);
    assert(a && b);
    const bool scaled = r.kind != RelativeKind::kDeadReckoning;
    any_scaled = any_scaled || scaled;
    auto* cost = new ceres::AutoDiffCostFunction<RelativeResidual, 3, 2, 1, 2, 1, 1>(
        new RelativeResidual{r.displacement, r.heading_change_rad, r.sqrt_information, scaled});
    ceres::LossFunction* loss = nullptr;
    if (r.kind == RelativeKind::kLoopClosure) {
      loss = new ceres::HuberLoss(options_.loop_closure_huber_sigma);
      ++out.loop_closures;
    } else if (r.kind == RelativeKind::kImageMotion) {
      loss = new ceres::HuberLoss(options_.motion_huber_sigma);
    }
    problem.AddResidualBlock(cost, loss, a->position, &a->heading_rad, b->position, &b->heading_rad,
                             &m.log_scale);
    ++out.factors;
  }
  for (const auto& p : m.position_priors) {
    Impl::Keyframe* k = m.Find(p.id);
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PositionPriorResidual, 2, 2>(
                                 new PositionPriorResidual{p.mean, p.sqrt_information}),
                             nullptr, k->position);
    any_position_prior = true;
    ++out.factors;
  }
  for (const auto& h : m.heading_priors) {
    Impl::Keyframe* k = m.Find(h.id);
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ScalarPriorResidual, 1, 1>(
                                 new ScalarPriorResidual{h.mean_rad, h.inv_sigma, true}),
                             new ceres::HuberLoss(options_.heading_huber_sigma), &k->heading_rad);
    any_heading_prior = true;
    ++out.factors;
  }
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<ScalarPriorResidual, 1, 1>(
          new ScalarPriorResidual{m.scale_prior_mean, m.scale_prior_inv_sigma, false}),
      nullptr, &m.log_scale);
  if (!any_scaled) problem.SetParameterBlockConstant(&m.log_scale);
  // Every keyframe must be in the problem (an isolated one keeps its value).
  for (auto& k : m.window) {
    if (!problem.HasParameterBlock(k.position)) problem.AddParameterBlock(k.position, 2);
    if (!problem.HasParameterBlock(&k.heading_rad)) problem.AddParameterBlock(&k.heading_rad, 1);
  }
  // Gauge: once keyframes have been dropped, the oldest left stands for everything before it;
  // without absolute priors, the first keyframe fixes where the graph sits.
  Impl::Keyframe& anchor = m.window.front();
  if (m.dropped_any || !any_position_prior) problem.SetParameterBlockConstant(anchor.position);
  if (m.dropped_any || !any_heading_prior) problem.SetParameterBlockConstant(&anchor.heading_rad);

  // Keep the values to restore them if the solve fails.
  std::vector<Impl::Keyframe> before(m.window.begin(), m.window.end());
  const double scale_before = m.log_scale;

  const ceres::Solver::Options solver_options = perception_internal::QuietSolverOptions(
      ceres::SPARSE_NORMAL_CHOLESKY, options_.max_iterations,
      options_.max_solver_time_s.value_or(perception_internal::kNoSolverTimeLimit));
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  out.message = summary.BriefReport();
  out.iterations = static_cast<int>(summary.iterations.size());
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  if (!summary.IsSolutionUsable()) {
    out.termination = SmootherTermination::kFailed;
    std::copy(before.begin(), before.end(), m.window.begin());
    m.log_scale = scale_before;
  } else {
    out.termination = summary.termination_type == ceres::CONVERGENCE
                          ? SmootherTermination::kConverged
                          : SmootherTermination::kBudget;
    for (auto& k : m.window) {
      k.heading_rad = WrapPi(k.heading_rad);
      m.Store(k);
    }
  }
  out.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::optional<Pose2D> TrajectorySmoother::Estimate(int id) const {
  if (id < 0 || id >= static_cast<int>(impl_->all_estimates.size())) return std::nullopt;
  return impl_->all_estimates[static_cast<std::size_t>(id)];
}

bool TrajectorySmoother::InWindow(int id) const { return impl_->Find(id) != nullptr; }

int TrajectorySmoother::keyframe_count() const {
  return static_cast<int>(impl_->all_estimates.size());
}

double TrajectorySmoother::scale() const { return std::exp(impl_->log_scale); }

}  // namespace aeroasis
