// `aeroasis plan`: the benchmark adapter of the planner. Reads an orienteering instance (OP or
// OPTW, told apart by its first line) and writes its plan (planning/orienteering_plan.hpp).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/planning/orienteering_instance.hpp"
#include "aeroasis/planning/orienteering_plan.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

struct PlanArgs {
  std::string instance_path;
  double time_limit_s = 1.0;
  std::uint64_t seed = 1;
  std::string out_path = "plan.json";
  std::optional<int> travel_decimals;  // OPTW rounding; default: the reader's (Solomon: 1)
  std::optional<int> max_iterations;
};

int RunPlan(const PlanArgs& args) {
  OrienteeringReadOptions read_options;
  if (args.travel_decimals) read_options.optw_travel_decimals = *args.travel_decimals;
  auto instance = ReadOrienteeringInstance(args.instance_path, read_options);
  if (!instance) {
    spdlog::error("{}", instance.error().message);
    return 2;
  }
  RouteOptimizerOptions options;
  options.time_limit_s = args.time_limit_s;
  options.seed = args.seed;
  if (args.max_iterations) options.max_iterations = *args.max_iterations;
  if (auto s = options.Validate(); !s) {
    spdlog::error("{}", s.error().message);
    return 2;
  }
  const bool optw = instance->format == OrienteeringFormat::kOptw;
  spdlog::info(
      "{}: {} instance, {} goals, deadline {}; time limit {} s, max {} iterations, seed {}",
      instance->path, optw ? "OPTW" : "OP", instance->problem.goal_count(),
      instance->problem.deadline_s(), options.time_limit_s, options.max_iterations, options.seed);

  auto plan = SolveOrienteeringInstance(*instance, options);
  if (!plan) {
    spdlog::error("{}", plan.error().message);
    return 1;
  }
  const std::string text = OrienteeringPlanJson(*instance, *plan);
  if (auto s = WriteFileAtomically(args.out_path, text.data(), text.size()); !s) {
    spdlog::error("{}", s.error().message);
    return 1;
  }
  spdlog::info(
      "{}: score {} with {} visits, back at {:.1f} (deadline {}); {} iterations in "
      "{:.3f} s, {}; written to {}",
      instance->name, plan->score, plan->checked.visits.size(), plan->checked.end_time_s,
      instance->problem.deadline_s(), plan->optimizer.iterations, plan->optimizer.elapsed_s,
      plan->optimizer.termination, args.out_path);
  return 0;
}

}  // namespace

void RegisterPlanCommand(CLI::App& app) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* cmd = app.add_subcommand(
      "plan", "Optimize the route of an orienteering instance (OP or OPTW) and write it as JSON");
  cmd->add_option("--optw", args->instance_path,
                  "instance file, OP ('Tmax P' first line) or OPTW ('k v N t' first line)")
      ->required();
  cmd->add_option("--time-limit", args->time_limit_s, "optimizer wall-clock budget in seconds")
      ->check(NumberIn(1e-3, 1e6, "s"))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "optimizer random seed")
      ->check(SeedNumber())
      ->capture_default_str();
  cmd->add_option("--max-iterations", args->max_iterations,
                  "stop after this many iterations (a run stopped this way is reproducible)")
      ->check(WholeNumberIn(0, std::numeric_limits<int>::max()));
  cmd->add_option("--travel-decimals", args->travel_decimals,
                  "OPTW travel time = distance rounded down to this many decimals (default 1, "
                  "Solomon)")
      ->check(WholeNumberIn(0, 9));
  cmd->add_option("--out", args->out_path, "output JSON file")->capture_default_str();
  cmd->callback([args] { SetExitCode(RunPlan(*args)); });
}

}  // namespace aeroasis::apps
