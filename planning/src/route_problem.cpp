#include "aeroasis/planning/route_problem.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace aeroasis {
namespace {

std::string NodeName(const RouteProblem& problem, int node) {
  return fmt::format("node {} (id '{}')", node, problem.nodes[static_cast<std::size_t>(node)].id);
}

}  // namespace

Status RouteProblem::Validate() const {
  const std::size_t n = nodes.size();
  if (n < 2) {
    return Fail(fmt::format("route problem: nodes: expected at least the two depots, got {}", n));
  }
  if (travel_s.size() != n * n) {
    return Fail(fmt::format("route problem: travel_s: expected {}x{} = {} entries, got {}", n, n,
                            n * n, travel_s.size()));
  }
  if (!travel_energy_wh.empty() && travel_energy_wh.size() != n * n) {
    return Fail(fmt::format("route problem: travel_energy_wh: expected empty or {} entries, got {}",
                            n * n, travel_energy_wh.size()));
  }
  for (std::size_t k = 0; k < n * n; ++k) {
    if (!std::isfinite(travel_s[k]) || travel_s[k] < 0) {
      return Fail(fmt::format("route problem: travel_s[{}][{}]: expected finite >= 0, got {}",
                              k / n, k % n, travel_s[k]));
    }
    if (!travel_energy_wh.empty() &&
        (!std::isfinite(travel_energy_wh[k]) || travel_energy_wh[k] < 0)) {
      return Fail(
          fmt::format("route problem: travel_energy_wh[{}][{}]: expected finite >= 0, got {}",
                      k / n, k % n, travel_energy_wh[k]));
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const RouteNode& node = nodes[i];
    const auto bad = [&](const char* field, double v, const char* expected) {
      return Fail(fmt::format("route problem: {}: {}: expected {}, got {}",
                              NodeName(*this, static_cast<int>(i)), field, expected, v));
    };
    if (!std::isfinite(node.value) || node.value < 0)
      return bad("value", node.value, "finite >= 0");
    if (!std::isfinite(node.service_s) || node.service_s < 0) {
      return bad("service_s", node.service_s, "finite >= 0");
    }
    if (std::isnan(node.window_open_s) || node.window_open_s == INFINITY) {
      return bad("window_open_s", node.window_open_s, "a number < +inf");
    }
    if (std::isnan(node.window_close_s) || node.window_close_s == -INFINITY) {
      return bad("window_close_s", node.window_close_s, "a number > -inf");
    }
    if (!std::isfinite(node.service_energy_wh) || node.service_energy_wh < 0) {
      return bad("service_energy_wh", node.service_energy_wh, "finite >= 0");
    }
    if (!std::isfinite(node.storage_bytes) || node.storage_bytes < 0) {
      return bad("storage_bytes", node.storage_bytes, "finite >= 0");
    }
  }
  if (!std::isfinite(start_time_s)) {
    return Fail(fmt::format("route problem: start_time_s: expected finite, got {}", start_time_s));
  }
  if (std::isnan(energy_budget_wh) || energy_budget_wh < 0) {
    return Fail(
        fmt::format("route problem: energy_budget_wh: expected >= 0, got {}", energy_budget_wh));
  }
  if (std::isnan(storage_budget_bytes) || storage_budget_bytes < 0) {
    return Fail(fmt::format("route problem: storage_budget_bytes: expected >= 0, got {}",
                            storage_budget_bytes));
  }
  std::vector<bool> seen(n, false);
  for (std::size_t k = 0; k < fixed_prefix.size(); ++k) {
    const int v = fixed_prefix[k];
    if (v < kRouteFirstGoalNode || v >= static_cast<int>(n)) {
      return Fail(
          fmt::format("route problem: fixed_prefix[{}]: expected a goal node in [{}, {}), "
                      "got {}",
                      k, kRouteFirstGoalNode, n, v));
    }
    if (seen[static_cast<std::size_t>(v)]) {
      return Fail(
          fmt::format("route problem: fixed_prefix[{}]: {} appears twice", k, NodeName(*this, v)));
    }
    seen[static_cast<std::size_t>(v)] = true;
  }
  return Ok();
}

Result<RouteSolution> EvaluateRoute(const RouteProblem& problem, const std::vector<int>& visits) {
  const int n = problem.size();
  if (n < 2 || problem.travel_s.size() != static_cast<std::size_t>(n) * n) {
    return Fail(fmt::format("route evaluation: malformed problem ({} nodes, {} travel entries)", n,
                            problem.travel_s.size()));
  }
  RouteSolution out;
  out.visits = visits;
  out.service_start_s.reserve(visits.size());
  std::vector<bool> seen(static_cast<std::size_t>(n), false);

  if (visits.size() < problem.fixed_prefix.size()) {
    return Fail(
        fmt::format("route evaluation: fixed prefix: expected the route to begin with the {} "
                    "committed goals, it has only {} visits",
                    problem.fixed_prefix.size(), visits.size()));
  }
  double time_s = problem.start_time_s;
  int at = kRouteStartNode;
  for (std::size_t k = 0; k < visits.size(); ++k) {
    const int v = visits[k];
    if (v < kRouteFirstGoalNode || v >= n) {
      return Fail(
          fmt::format("route evaluation: visit {}: node index {} is not a goal (expected "
                      "[{}, {}))",
                      k, v, kRouteFirstGoalNode, n));
    }
    const RouteNode& node = problem.nodes[static_cast<std::size_t>(v)];
    if (k < problem.fixed_prefix.size() && problem.fixed_prefix[k] != v) {
      return Fail(
          fmt::format("route evaluation: visit {}: {} breaks the fixed prefix (expected "
                      "{})",
                      k, NodeName(problem, v), NodeName(problem, problem.fixed_prefix[k])));
    }
    if (seen[static_cast<std::size_t>(v)]) {
      return Fail(
          fmt::format("route evaluation: visit {}: {} is visited twice", k, NodeName(problem, v)));
    }
    seen[static_cast<std::size_t>(v)] = true;

    const double arrival_s = time_s + problem.TravelS(at, v);
    const double start_s = std::max(arrival_s, node.window_open_s);
    if (start_s > node.window_close_s + kRouteTolerance) {
      return Fail(
          fmt::format("route evaluation: visit {}: {}: time window: service would start at "
                      "{:.6g} s, after the window closes at {:.6g} s",
                      k, NodeName(problem, v), start_s, node.window_close_s));
    }
    out.energy_wh += problem.TravelEnergyWh(at, v) + node.service_energy_wh;
    out.storage_bytes += node.storage_bytes;
    out.value += node.value;
    out.service_start_s.push_back(start_s);
    time_s = start_s + node.service_s;
    at = v;
    if (out.energy_wh > problem.energy_budget_wh + kRouteTolerance) {
      return Fail(
          fmt::format("route evaluation: visit {}: {}: energy: {:.6g} Wh used, over the "
                      "budget of {:.6g} Wh",
                      k, NodeName(problem, v), out.energy_wh, problem.energy_budget_wh));
    }
    if (out.storage_bytes > problem.storage_budget_bytes + kRouteTolerance) {
      return Fail(
          fmt::format("route evaluation: visit {}: {}: storage: {:.6g} bytes used, over the "
                      "budget of {:.6g} bytes",
                      k, NodeName(problem, v), out.storage_bytes, problem.storage_budget_bytes));
    }
  }
  out.end_time_s = time_s + problem.TravelS(at, kRouteEndNode);
  out.energy_wh += problem.TravelEnergyWh(at, kRouteEndNode);
  const double deadline_s = problem.deadline_s();
  if (out.end_time_s > deadline_s + kRouteTolerance) {
    return Fail(
        fmt::format("route evaluation: end depot {}: deadline: arrival at {:.6g} s, after "
                    "the deadline {:.6g} s",
                    NodeName(problem, kRouteEndNode), out.end_time_s, deadline_s));
  }
  if (out.energy_wh > problem.energy_budget_wh + kRouteTolerance) {
    return Fail(
        fmt::format("route evaluation: end depot {}: energy: {:.6g} Wh used on arrival, over "
                    "the budget of {:.6g} Wh",
                    NodeName(problem, kRouteEndNode), out.energy_wh, problem.energy_budget_wh));
  }
  return out;
}

}  // namespace aeroasis
