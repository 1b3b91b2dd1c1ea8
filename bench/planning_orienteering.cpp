// Scores the planner's route optimizer on the orienteering benchmark library
// (../shared/data/orienteering: every instance in reference_scores.csv, OP and OPTW) and measures
// how fast it re-plans a 100- and a 1000-goal mission after small updates from a warm start.
//
//   planning_orienteering [--time-limit S] [--filter SUBSTRING] [--seed N]
//                         [--no-benchmark] [--no-responsiveness]
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/core/statistics.hpp"
#include "aeroasis/planning/orienteering_instance.hpp"
#include "aeroasis/planning/route_optimizer.hpp"
#include "aeroasis/planning/route_problem.hpp"

namespace {

using aeroasis::Median;

using aeroasis::EvaluateRoute;
using aeroasis::OptimizeRoute;
using aeroasis::RouteOptimizerOptions;
using aeroasis::RouteProblem;
using aeroasis::RouteSolution;

struct Args {
  double time_limit_s = 1.0;
  std::string filter;
  std::uint64_t seed = 1;
  bool benchmark = true;
  bool responsiveness = true;
};

bool ParseArgs(int argc, char** argv, Args& args) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (a == "--time-limit") {
      const char* v = value();
      if (v == nullptr || std::atof(v) <= 0) return false;
      args.time_limit_s = std::atof(v);
    } else if (a == "--filter") {
      const char* v = value();
      if (v == nullptr) return false;
      args.filter = v;
    } else if (a == "--seed") {
      const char* v = value();
      if (v == nullptr) return false;
      args.seed = std::strtoull(v, nullptr, 10);
    } else if (a == "--no-benchmark") {
      args.benchmark = false;
    } else if (a == "--no-responsiveness") {
      args.responsiveness = false;
    } else {
      return false;
    }
  }
  return true;
}

std::string FamilyOf(const std::string& instance) {
  const std::size_t slash = instance.find('/');
  const std::string dir = instance.substr(0, slash);
  if (dir != "optw") return dir;
  const std::string stem = instance.substr(slash + 1);
  std::size_t k = 0;
  while (k < stem.size() && std::isalpha(static_cast<unsigned char>(stem[k])) != 0) ++k;
  return "optw/" + stem.substr(0, k);
}

int RunBenchmark(const Args& args) {
  const std::string dir = std::string(AEROASIS_SHARED_DATA_DIR) + "/orienteering/";
  std::ifstream csv(dir + "reference_scores.csv");
  if (!csv) {
    fmt::print(stderr, "cannot open {}reference_scores.csv\n", dir);
    return 1;
  }
  std::string line;
  std::getline(csv, line);  // header
  struct Row {
    std::string instance;
    double reference = 0;
    std::string kind;
  };
  std::vector<Row> rows;
  while (std::getline(csv, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    Row r;
    std::string ref;
    std::getline(ss, r.instance, ',');
    std::getline(ss, ref, ',');
    std::getline(ss, r.kind, ',');
    r.reference = std::atof(ref.c_str());
    if (args.filter.empty() || r.instance.find(args.filter) != std::string::npos) {
      rows.push_back(r);
    }
  }
  fmt::print("orienteering benchmark: {} instances, time limit {:.2f} s each, seed {}\n",
             rows.size(), args.time_limit_s, args.seed);
  fmt::print("{:<52} {:>7} {:>7} {:>7} {:>7} {:>7} {:>8}  {}\n", "instance", "score", "ref",
             "ratio", "time_s", "best_s", "iters", "kind");
  std::vector<double> ratios;
  std::vector<double> times;
  std::vector<double> best_times;
  std::map<std::string, std::vector<double>> family_ratios;
  int failures = 0;
  int at_or_above = 0;
  for (const Row& row : rows) {
    auto inst = aeroasis::ReadOrienteeringInstance(dir + row.instance + ".txt");
    if (!inst) {
      fmt::print("{:<52} ERROR {}\n", row.instance, inst.error().message);
      ++failures;
      continue;
    }
    RouteOptimizerOptions options;
    options.time_limit_s = args.time_limit_s;
    options.seed = args.seed;
    const auto summary = OptimizeRoute(inst->problem, options);
    const auto checked = EvaluateRoute(inst->problem, summary.best.visits);
    if (!checked) {
      fmt::print("{:<52} INFEASIBLE {}\n", row.instance, checked.error().message);
      ++failures;
      continue;
    }
    const double score = checked->value + inst->depot_score;
    const double ratio = row.reference > 0 ? score / row.reference : 1.0;
    if (score >= row.reference - 1e-9) ++at_or_above;
    ratios.push_back(ratio);
    times.push_back(summary.elapsed_s);
    best_times.push_back(summary.best_elapsed_s);
    family_ratios[FamilyOf(row.instance)].push_back(ratio);
    fmt::print("{:<52} {:>7.0f} {:>7.0f} {:>7.4f} {:>7.3f} {:>7.3f} {:>8}  {}\n", row.instance,
               score, row.reference, ratio, summary.elapsed_s, summary.best_elapsed_s,
               summary.iterations, row.kind);
    std::fflush(stdout);
  }
  if (ratios.empty()) return failures > 0 ? 1 : 0;
  const auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  fmt::print("\nper family: mean ratio (instances, min ratio)\n");
  for (const auto& [family, v] : family_ratios) {
    fmt::print("  {:<16} {:.4f}  ({} instances, min {:.4f})\n", family, mean(v), v.size(),
               *std::min_element(v.begin(), v.end()));
  }
  std::vector<double> op;
  std::vector<double> optw;
  for (const auto& [family, v] : family_ratios) {
    (family.rfind("optw", 0) == 0 ? optw : op)
        .insert((family.rfind("optw", 0) == 0 ? optw : op).end(), v.begin(), v.end());
  }
  if (!op.empty()) fmt::print("  {:<16} {:.4f}  ({} instances)\n", "all OP", mean(op), op.size());
  if (!optw.empty()) {
    fmt::print("  {:<16} {:.4f}  ({} instances)\n", "all OPTW", mean(optw), optw.size());
  }
  fmt::print(
      "\nmean ratio {:.4f} over {} instances; {} at or above the reference; median time "
      "{:.3f} s (max {:.3f} s); the best plan was found after a median {:.3f} s (max {:.3f} "
      "s); {} failures\n",
      mean(ratios), ratios.size(), at_or_above, Median(times),
      *std::max_element(times.begin(), times.end()), Median(best_times),
      *std::max_element(best_times.begin(), best_times.end()), failures);
  return failures > 0 ? 1 : 0;
}

// A synthetic mission: goals scattered over a square, with time windows, observation durations,
// an energy budget and storage, oversubscribed so that roughly a third fits.
struct Mission {
  RouteProblem problem;
  std::vector<double> x_m;
  std::vector<double> y_m;
};

constexpr double kAirspeedMps = 8.0;
constexpr double kCruisePowerW = 400.0;

void SetTravel(Mission& mission, const std::vector<double>& wind_factor) {
  const std::size_t n = mission.x_m.size();
  RouteProblem& p = mission.problem;
  p.travel_s.assign(n * n, 0.0);
  p.travel_energy_wh.assign(n * n, 0.0);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = 0; b < n; ++b) {
      const double d = std::hypot(mission.x_m[a] - mission.x_m[b], mission.y_m[a] - mission.y_m[b]);
      const double t = d / kAirspeedMps * wind_factor[a * n + b];
      p.travel_s[a * n + b] = t;
      p.travel_energy_wh[a * n + b] = t * kCruisePowerW / 3600.0;
    }
  }
}

Mission MakeMission(int goals, std::mt19937_64& rng) {
  Mission mission;
  const double side_m = 2000.0 * std::sqrt(static_cast<double>(goals));
  const double horizon_s = 40.0 * static_cast<double>(goals) * 60.0 / 4.0;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  RouteProblem& p = mission.problem;
  const auto add = [&](double x, double y, aeroasis::RouteNode node) {
    mission.x_m.push_back(x);
    mission.y_m.push_back(y);
    p.nodes.push_back(std::move(node));
  };
  aeroasis::RouteNode depot;
  depot.id = "start";
  add(0.5 * side_m, 0.5 * side_m, depot);
  depot.id = "end";
  depot.window_close_s = horizon_s;
  add(0.5 * side_m, 0.5 * side_m, depot);
  for (int g = 0; g < goals; ++g) {
    aeroasis::RouteNode node;
    node.id = fmt::format("obs-{}", g);
    node.value = 1.0 + std::floor(10.0 * unit(rng));
    node.service_s = 60.0 + 540.0 * unit(rng);
    if (unit(rng) < 0.6) {  // windowed observations (lighting, overpass)
      node.window_open_s = horizon_s * unit(rng) * 0.9;
      node.window_close_s = node.window_open_s + 1800.0 + 5400.0 * unit(rng);
    }
    node.service_energy_wh = node.service_s * 150.0 / 3600.0;
    node.storage_bytes = 2e8 * (0.5 + unit(rng));
    add(side_m * unit(rng), side_m * unit(rng), node);
  }
  const std::size_t n = mission.x_m.size();
  SetTravel(mission, std::vector<double>(n * n, 1.0));
  p.energy_budget_wh = horizon_s * 0.8 * kCruisePowerW / 3600.0;
  p.storage_budget_bytes = 2e8 * static_cast<double>(goals) * 0.35;
  return mission;
}

void RunResponsiveness(int goals, int updates, const Args& args) {
  std::mt19937_64 rng(args.seed * 7919 + static_cast<std::uint64_t>(goals));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Mission mission = MakeMission(goals, rng);
  const std::size_t n0 = mission.x_m.size();
  std::vector<double> wind(n0 * n0, 1.0);

  RouteOptimizerOptions cold;
  cold.time_limit_s = goals <= 100 ? 1.0 : 5.0;
  cold.seed = args.seed;
  const auto base = OptimizeRoute(mission.problem, cold);
  fmt::print("\n{} goals: initial plan {} visits, value {:.0f} ({:.3f} s, {} iterations)\n", goals,
             base.best.visits.size(), base.best.value, base.elapsed_s, base.iterations);

  // Re-planning: warm start from the plan in force, small destroy steps, no annealing, and stop
  // once a couple of dozen iterations bring no improvement. This is the per-update budget the
  // onboard planner is meant to use: it runs every cycle, so improvement also accumulates over
  // cycles. The repair alone (max_iterations = 0: shed, refill, polish) is timed separately: it
  // is the latency to a feasible plan again.
  RouteOptimizerOptions replan;
  replan.time_limit_s = 1.0;
  replan.max_stagnant_iterations = goals <= 100 ? 25 : 15;
  replan.max_removal_fraction = 0.2;
  replan.restart_stagnant_iterations = 20;
  replan.temperature_fraction = 0;
  replan.neighbor_count = 15;
  replan.seed = args.seed;
  RouteOptimizerOptions repair_only = replan;
  repair_only.max_iterations = 0;

  RouteSolution plan = base.best;
  std::vector<double> times_ms;
  std::vector<double> repair_times_ms;
  std::vector<double> gaps;
  int infeasible = 0;
  for (int u = 0; u < updates; ++u) {
    const int kind = u % 3;
    std::string what;
    if (kind == 0) {  // a new goal from onboard analysis
      const double side_m = 2000.0 * std::sqrt(static_cast<double>(goals));
      aeroasis::RouteNode node;
      node.id = fmt::format("new-{}", u);
      node.value = 8.0 + std::floor(3.0 * unit(rng));
      node.service_s = 120.0;
      node.service_energy_wh = node.service_s * 150.0 / 3600.0;
      node.storage_bytes = 2e8;
      mission.x_m.push_back(side_m * unit(rng));
      mission.y_m.push_back(side_m * unit(rng));
      mission.problem.nodes.push_back(node);
      const std::size_t n = mission.x_m.size();
      std::vector<double> grown(n * n, 1.0);
      for (std::size_t a = 0; a + 1 < n; ++a) {
        for (std::size_t b = 0; b + 1 < n; ++b) grown[a * n + b] = wind[a * (n - 1) + b];
      }
      wind = std::move(grown);
      what = "new goal";
    } else if (kind == 1) {  // wind change: legs heading into a sector get slower or faster
      const std::size_t n = mission.x_m.size();
      const double heading = 2.0 * M_PI * unit(rng);
      const double factor = unit(rng) < 0.5 ? 1.25 : 0.85;
      for (std::size_t a = 0; a < n; ++a) {
        for (std::size_t b = 0; b < n; ++b) {
          const double dir =
              std::atan2(mission.y_m[b] - mission.y_m[a], mission.x_m[b] - mission.x_m[a]);
          if (std::cos(dir - heading) > 0.7) wind[a * n + b] = factor;
        }
      }
      what = factor > 1 ? "headwind" : "tailwind";
    } else {  // late arrival at the next goal: the clock moves on, that goal is committed
      mission.problem.start_time_s += 120.0 + 600.0 * unit(rng);
      if (mission.problem.fixed_prefix.empty() && !plan.visits.empty()) {
        mission.problem.fixed_prefix = {plan.visits.front()};
      }
      what = "late arrival";
    }
    const std::size_t n = mission.x_m.size();
    SetTravel(mission, wind);
    const auto t_repair = std::chrono::steady_clock::now();
    const auto repaired = OptimizeRoute(mission.problem, repair_only, &plan);
    const double repair_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_repair)
            .count();
    repair_times_ms.push_back(repair_ms);
    if (!EvaluateRoute(mission.problem, repaired.best.visits)) ++infeasible;
    const auto t0 = std::chrono::steady_clock::now();
    const auto summary = OptimizeRoute(mission.problem, replan, &plan);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    times_ms.push_back(ms);
    if (!EvaluateRoute(mission.problem, summary.best.visits)) ++infeasible;
    // Quality of the quick re-plan against a cold optimization of the same problem (only for
    // the small mission, where a cold run is cheap).
    double gap = 0;
    if (goals <= 100) {
      RouteOptimizerOptions reference = cold;
      reference.time_limit_s = 0.3;
      const auto ref = OptimizeRoute(mission.problem, reference);
      gap = ref.best.value > 0 ? summary.best.value / ref.best.value : 1.0;
      gaps.push_back(gap);
    }
    fmt::print(
        "  update {:2} {:<12} {:4} goals: repair {:7.2f} ms (value {:.0f}), re-plan {:7.2f} "
        "ms, {:3} iterations, value {:.0f}{}{}\n",
        u, what, n - 2, repair_ms, repaired.best.value, ms, summary.iterations, summary.best.value,
        summary.shed_by_repair.empty()
            ? std::string()
            : fmt::format(", shed {} by repair", summary.shed_by_repair.size()),
        goals <= 100 ? fmt::format(", {:.3f} of a 0.3 s cold run", gap) : std::string());
    plan = summary.best;
  }
  fmt::print(
      "{} goals: median re-plan {:.2f} ms, max {:.2f} ms over {} updates (target {}); "
      "median repair alone {:.2f} ms, max {:.2f} ms; {} infeasible",
      goals, Median(times_ms), *std::max_element(times_ms.begin(), times_ms.end()), updates,
      goals <= 100 ? "< 10 ms" : "< 1000 ms", Median(repair_times_ms),
      *std::max_element(repair_times_ms.begin(), repair_times_ms.end()), infeasible);
  if (!gaps.empty()) fmt::print("; value vs cold run: median {:.3f}", Median(gaps));
  fmt::print("\n");
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!ParseArgs(argc, argv, args)) {
    fmt::print(stderr,
               "usage: {} [--time-limit S] [--filter SUBSTRING] [--seed N] [--no-benchmark] "
               "[--no-responsiveness]\n",
               argv[0]);
    return 2;
  }
  int rc = 0;
  if (args.benchmark) rc = RunBenchmark(args);
  if (args.responsiveness) {
    fmt::print("\nresponsiveness: re-planning from a warm start after small updates\n");
    RunResponsiveness(100, 21, args);
    RunResponsiveness(1000, 21, args);
  }
  return rc;
}
