#pragma once
// The solver settings every Ceres problem in perception uses (internal): one thread, since a
// frame's budget is one core, and silent.
#include <ceres/solver.h>

namespace aeroasis::perception_internal {

// Ceres's own default time limit: effectively none.
inline constexpr double kNoSolverTimeLimit = 1e9;

inline ceres::Solver::Options QuietSolverOptions(ceres::LinearSolverType linear_solver,
                                                 int max_iterations,
                                                 double max_time_s = kNoSolverTimeLimit) {
  ceres::Solver::Options o;
  o.linear_solver_type = linear_solver;
  o.max_num_iterations = max_iterations;
  o.max_solver_time_in_seconds = max_time_s;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  return o;
}

}  // namespace aeroasis::perception_internal
