#pragma once
// Drift reduction over a sliding window of keyframes: a 2-D pose graph (east, north,
// heading per keyframe) solved with Ceres over
//   - IBME relative motions between successive keyframes, scaled by one shared IBME scale
//     parameter (with the navigation filter's estimate as its prior),
//   - loop closures: IBME between a new keyframe and an older one that sees the same ground
//     (a survey's next line, an orbit), under a robust loss so that one bad closure cannot
//     drag the graph,
//   - dead-reckoning relative motions across gaps where frames did not overlap (the filter's
//     own estimate of the motion since the keyframe, with its covariance),
//   - absolute priors: GPS positions where GPS was used, compass headings the filter accepted.
// Keyframes older than the window are dropped with their factors; once that has happened, the
// oldest keyframe left is held fixed (the window's anchor), so memory and solve time stay
// bounded on a long flight. Each solve rebuilds the problem from the window (a few dozen poses:
// well under the cost of registering one frame) with an iteration and time budget.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

struct SmootherOptions {
  int window_keyframes = 60;  // keyframes kept as variables
  int max_iterations = 50;    // per solve
  // A wall-clock limit per solve, unset by default: a limit read off the host's clock makes a
  // run depend on the machine's load, where the same frames must give the same trajectory.
  std::optional<double> max_solver_time_s;
  // Robust (Huber) loss scales, in standard deviations of each factor: consecutive IBME, loop
  // closures (which may pair similar-looking but different ground), compass headings.
  double motion_huber_sigma = 3.0;
  double loop_closure_huber_sigma = 2.0;
  double heading_huber_sigma = 3.0;

  static const ParameterTable<SmootherOptions>& Parameters();
  Status Validate(std::string_view source = "smoother") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

struct Pose2D {
  Eigen::Vector2d position_en_m = Eigen::Vector2d::Zero();
  double heading_deg = 0;  // clockwise from north
};

enum class RelativeKind {
  kImageMotion,    // IBME between successive keyframes
  kLoopClosure,    // IBME between a keyframe and an older, non-successive one
  kDeadReckoning,  // the filter's coasting estimate across a gap
};
const char* RelativeKindName(RelativeKind kind);

enum class SmootherTermination {
  kNotRun,     // nothing to solve yet
  kConverged,  // Ceres converged
  kBudget,     // stopped at the iteration or time budget; the estimate is still usable
  kFailed,     // the solver failed; estimates are left as they were
};
const char* SmootherTerminationName(SmootherTermination termination);

struct SmootherSummary {
  SmootherTermination termination = SmootherTermination::kNotRun;
  std::string message;  // Ceres' own report line
  int keyframes = 0;    // variables in the window
  int factors = 0;
  int loop_closures = 0;  // loop-closure factors in the window
  int iterations = 0;
  double initial_cost = 0;
  double final_cost = 0;
  double solve_ms = 0;
};

class TrajectorySmoother {
 public:
  explicit TrajectorySmoother(SmootherOptions options = {});
  ~TrajectorySmoother();
  TrajectorySmoother(TrajectorySmoother&&) noexcept;
  TrajectorySmoother& operator=(TrajectorySmoother&&) noexcept;

  const SmootherOptions& options() const { return options_; }

  // Adds a keyframe with its initial estimate (the filter's) and returns its id; ids count up
  // from 0. The oldest keyframe leaves the window when the window is full.
  int AddKeyframe(MissionTime t, const Pose2D& initial);
  // Absolute priors. Ids outside the window are ignored (false).
  bool AddPositionPrior(int id, const Eigen::Vector2d& position_en_m, const Eigen::Matrix2d& cov);
  bool AddHeadingPrior(int id, double heading_deg, double sigma_deg);
  // A relative motion from keyframe `from` to `to` in from's level frame (forward, left), with the
  // heading change, and the covariance of (forward m, left m, heading change rad). A
  // kDeadReckoning motion given again between the same two keyframes REPLACES the one given
  // before (the navigator widens a gap's covariance once place recognition finds the gap further
  // off than it said); image motions and loop closures add up. False, and nothing added, for an
  // id outside the window, from == to, or a non-finite or non-positive-definite covariance.
  bool AddRelative(int from, int to, const Eigen::Vector2d& displacement_level_m,
                   double heading_change_deg, const Eigen::Matrix3d& covariance, RelativeKind kind);
  // Prior of the shared IBME log-scale (true displacement = exp(log_scale) * measured).
  void SetScalePrior(double log_scale, double sigma);

  SmootherSummary Solve();

  // The current estimate of a keyframe: in the window, the last solve's; dropped keyframes keep
  // the value they left with. nullopt for an id never added.
  std::optional<Pose2D> Estimate(int id) const;
  bool InWindow(int id) const;
  int keyframe_count() const;  // added so far
  double scale() const;        // exp of the estimated log-scale

 private:
  SmootherOptions options_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aeroasis
