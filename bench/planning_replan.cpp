// Responsiveness of the continuous planner: the wall time of one ContinuousPlanner::Step after an
// update (a new goal, a wind change, an early arrival) on plans of 100 and 1000 goals, median over
// repeated updates on one core. Targets: 100 goals < 10 ms, 1000 goals < 1 s.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "aeroasis/core/statistics.hpp"
#include "aeroasis/planning/continuous_planner.hpp"

namespace {

using aeroasis::Median;

using aeroasis::ContinuousPlanner;
using aeroasis::GeoPoint;
using aeroasis::LocalFrame;
using aeroasis::ObservationGoal;
using aeroasis::VehicleStateUpdate;

struct Figures {
  double first_ms = 0;
  double median_new_goal_ms = 0;
  double median_wind_ms = 0;
  double median_arrival_ms = 0;
  std::size_t planned = 0;
};

Figures Run(int goal_count, int updates) {
  const GeoPoint origin{34.6, -117.38, 850};
  const LocalFrame frame(origin);
  aeroasis::PlannerOptions options;
  // An oversubscribed field: goals scattered over 12 km, a 3-hour mission.
  options.mission_end_s = 3 * 3600;
  options.home = GeoPoint{origin.lat_deg, origin.lon_deg, 0};
  options.altitude_m = 1050;
  options.iterations_per_step = goal_count <= 100 ? 2000 : 4000;
  options.stagnant_iterations = goal_count <= 100 ? 25 : 15;
  options.time_budget_s = goal_count <= 100 ? 0.01 : 1.0;
  aeroasis::VehicleProfile profile = aeroasis::VehicleProfile::JplFieldAerobot();
  profile.battery_capacity_wh = 2000;  // a long-endurance variant, so time and energy both bind
  ContinuousPlanner planner(profile, frame, options);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> pos(-6000, 6000), prio(1, 10);
  const auto add_goal = [&](int i, double now) {
    ObservationGoal g;
    g.id = fmt::format("g{}", i);
    const GeoPoint p = frame.ToGeo({pos(rng), pos(rng), 0});
    g.target = {p.lat_deg, p.lon_deg, 0};
    g.priority = prio(rng);
    (void)planner.AddGoal(g, now);
  };
  for (int i = 0; i < goal_count; ++i) add_goal(i, 0);
  const auto state = [&](double t, Eigen::Vector2d wind) {
    VehicleStateUpdate u;
    u.t = t;
    u.position = frame.ToGeo({0, 0, 200});
    u.wind_en_mps = wind;
    u.battery_soc = 0.95;
    planner.ProcessMessage(u);
  };
  const auto timed_step = [&](double t) {
    const auto start = std::chrono::steady_clock::now();
    planner.Step(t);
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
        .count();
  };
  Figures f;
  state(0, {2, 0});
  f.first_ms = timed_step(0);
  std::vector<double> new_goal, wind, arrival;
  double t = 1;
  for (int k = 0; k < updates; ++k, t += 1) {
    add_goal(goal_count + k, t);
    state(t, {2, 0});
    new_goal.push_back(timed_step(t));
    t += 1;
    state(t, {2.0 + std::sin(k), std::cos(k)});
    wind.push_back(timed_step(t));
    t += 1;
    // Early arrival: the executing observation completes now, well before its ETA.
    if (!planner.plan().observations.empty()) {
      const std::string id = planner.plan().observations.front().goal_id;
      aeroasis::ActivityStatus done;
      done.t = t;
      done.id = id;
      done.observation_id = id;
      done.state = aeroasis::ActivityState::kCompleted;
      done.reason = "captured";
      planner.ProcessMessage(done);
    }
    state(t, {2, 0});
    arrival.push_back(timed_step(t));
  }
  f.median_new_goal_ms = Median(new_goal);
  f.median_wind_ms = Median(wind);
  f.median_arrival_ms = Median(arrival);
  f.planned = planner.plan().observations.size();
  return f;
}

}  // namespace

int main() {
  fmt::print(
      "continuous planner replanning time (ContinuousPlanner::Step, wall clock, one core)\n");
  fmt::print("{:>6} {:>10} {:>14} {:>14} {:>16} {:>8}\n", "goals", "first ms", "new goal ms",
             "wind ms", "early arrival ms", "planned");
  for (int n : {100, 1000}) {
    const Figures f = Run(n, n <= 100 ? 21 : 7);
    fmt::print("{:>6} {:>10.1f} {:>14.2f} {:>14.2f} {:>16.2f} {:>8}\n", n, f.first_ms,
               f.median_new_goal_ms, f.median_wind_ms, f.median_arrival_ms, f.planned);
  }
  fmt::print("targets: median < 10 ms at 100 goals, < 1000 ms at 1000 goals\n");
  return 0;
}
