// The planner and executive flying whole missions on the simulated aerobot (closed_loop.hpp, no
// cameras): the planner's energy projection against the simulated battery, the reserve under
// every injected fault, safe mode, the return home, and stable plans.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "aeroasis/core/random.hpp"
#include "aeroasis/mission/scenario.hpp"
#include "planning/closed_loop.hpp"

namespace aeroasis {
namespace {

using testing::ClosedLoopFaults;
using testing::ClosedLoopRun;
using testing::FlyClosedLoop;

Scenario FieldDemo(std::uint64_t seed) {
  Scenario s = LoadScenario("field-demo").value();
  s.seed = seed;
  return s;
}

// The planner's projected end-of-mission energy agrees with the simulated battery,
// from the last plan that changed (the plan then flown to the end: the last goals, the return
// home and the hold). A projection made tens of minutes ahead meets winds no estimate knew (a
// seed whose home turns windy draws 30 Wh more than projected); over seeds that error averages
// out and what remains is the power model's. Twenty seeds leave a standard error of about 3 %
// from the weather alone, so the mean is taken over 60 (about a second of CPU each here, without
// cameras; each seed's figures are printed): within 5 % of the mean energy drawn.
TEST(PowerModel, PlannedEndOfMissionEnergyAgreesWithTheSimulatedBatteryWithin5PercentOverSeeds) {
  double error_sum_wh = 0, drawn_sum_wh = 0;
  constexpr int kSeeds = 60;
  for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
    const ClosedLoopRun run = FlyClosedLoop(FieldDemo(seed));
    ASSERT_GE(run.projection_made_s, 0) << run.log;
    const double drawn_wh = run.energy_at_projection_wh - run.true_end_wh;
    ASSERT_GT(drawn_wh, 20) << "seed " << seed;
    error_sum_wh += run.projected_end_wh - run.true_end_wh;
    std::printf(
        "seed %d: projected at t=%.0f s %.1f Wh at the end, flown %.1f Wh (%.1f Wh drawn)\n",
        static_cast<int>(seed), run.projection_made_s, run.projected_end_wh, run.true_end_wh,
        drawn_wh);
    drawn_sum_wh += drawn_wh;
  }
  EXPECT_LE(std::abs(error_sum_wh), 0.05 * drawn_sum_wh)
      << "mean projection error " << error_sum_wh / kSeeds << " Wh of " << drawn_sum_wh / kSeeds
      << " Wh drawn";
}

void ExpectReserveHeldAndHome(const ClosedLoopRun& run, const Scenario& s) {
  EXPECT_FALSE(run.reserve_crossed_outside_safe_mode)
      << "min state of charge " << run.min_soc << "\n"
      << run.log;
  EXPECT_LE(run.end_distance_from_home_m, s.mission.home_tolerance_m) << run.log;
}

TEST(Reserve, IsHeldAndTheAerobotIsHomeAtTheEndOfANominalMission) {
  const Scenario s = FieldDemo(7);
  const ClosedLoopRun run = FlyClosedLoop(s);
  ExpectReserveHeldAndHome(run, s);
  EXPECT_FALSE(run.safe_mode) << run.log;
  EXPECT_EQ(run.executed, 2) << run.log;
  EXPECT_GE(run.min_soc, s.mission.energy_reserve_fraction);
}

TEST(Reserve, IsHeldAfterABatteryLossTheMissionCanAbsorb) {
  const Scenario s = FieldDemo(3);
  ClosedLoopFaults f;
  f.battery_loss_at_s = 200;
  f.battery_loss_fraction = 0.08;
  const ClosedLoopRun run = FlyClosedLoop(s, f);
  ExpectReserveHeldAndHome(run, s);
  EXPECT_GE(run.min_soc, s.mission.energy_reserve_fraction) << run.log;
}

TEST(Reserve, IsHeldThroughAGpsOutage) {
  const Scenario s = FieldDemo(4);
  ClosedLoopFaults f;
  f.gps_outage_at_s = 60;
  f.gps_outage_s = 120;  // dead reckoning on compass and anemometer (no camera here)
  const ClosedLoopRun run = FlyClosedLoop(s, f);
  ExpectReserveHeldAndHome(run, s);
  EXPECT_GE(run.min_soc, s.mission.energy_reserve_fraction) << run.log;
}

TEST(Reserve, IsHeldWhenTheWindBlowsHarderThanAnyEstimateSoFar) {
  const Scenario s = FieldDemo(5);
  ClosedLoopFaults f;
  f.wind_gain_at_s = 300;
  f.wind_gain = 1.5;  // 5 m/s becomes 7.5 m/s: station-keeping costs far more
  const ClosedLoopRun run = FlyClosedLoop(s, f);
  EXPECT_FALSE(run.reserve_crossed_outside_safe_mode)
      << "min state of charge " << run.min_soc << "\n"
      << run.log;
}

// Half again the wind from ten minutes in: holding station at home until the end would drain
// the battery below the reserve. The field aerobot lands there at the reserve instead.
TEST(Reserve, IsKeptByLandingAtHomeWhenHoldingToTheEndWouldCrossIt) {
  const Scenario s = FieldDemo(5);
  ASSERT_TRUE(s.mission.land_on_reserve);
  ClosedLoopFaults f;
  f.wind_gain_at_s = 600;
  f.wind_gain = 1.5;
  const ClosedLoopRun run = FlyClosedLoop(s, f);
  EXPECT_GE(run.min_soc, s.mission.energy_reserve_fraction) << run.log;
  EXPECT_LE(run.min_soc, s.mission.energy_reserve_fraction + 0.02) << "it never had to land";
  EXPECT_NE(run.log.find("safe_mode land"), std::string::npos) << run.log;
  EXPECT_LE(run.end_distance_from_home_m, s.mission.home_tolerance_m) << run.log;
  // Without landing the same flight crosses the reserve: the test flies the case it claims.
  Scenario no_landing = s;
  no_landing.mission.land_on_reserve = false;
  EXPECT_LT(FlyClosedLoop(no_landing, f).min_soc, s.mission.energy_reserve_fraction);
}

TEST(SafeMode, IsEnteredWhenABatteryLossLeavesTooLittleToKeepTheReserve) {
  const Scenario s = FieldDemo(2);
  ClosedLoopFaults f;
  f.battery_loss_at_s = 30;  // on the way to the first goal
  f.battery_loss_fraction = 0.6;
  const ClosedLoopRun run = FlyClosedLoop(s, f);
  EXPECT_TRUE(run.safe_mode) << run.log;
  // Nothing is flown after it.
  const std::size_t entered = run.log.find("safe_mode");
  ASSERT_NE(entered, std::string::npos) << run.log;
  EXPECT_EQ(run.log.find("->executed", entered), std::string::npos) << run.log;
  // Entered before the reserve was crossed (the loss left it above), not after.
  EXPECT_FALSE(run.reserve_crossed_outside_safe_mode) << run.log;
}

// A goal at the edge of the time the mission allows, waiting in the plan behind one that holds
// for its window: every estimate of the headwind on the way to it moves its return home across
// the deadline. Planning on the last noisy estimate without margins, it thrashes.
Scenario ThrashingScenario() {
  Scenario s = FieldDemo(1);
  s.duration_s = 1400;
  s.mission.home = s.origin;
  s.mission.home.alt_m = 0;
  s.mission.goals_yaml = R"(goals:
  - {id: near-east, lat_deg: 34.5975, lon_deg: -117.37754, priority: 5, tolerance_m: 30,
     window_open_s: 600}
  - {id: far-west, lat_deg: 34.5975, lon_deg: -117.408104, priority: 4, tolerance_m: 30}
)";
  return s;
}

TEST(PlanStability, AGoalAtTheLimitFlipsAtMostTwiceWhileWithoutHysteresisItThrashes) {
  const ClosedLoopRun without = FlyClosedLoop(ThrashingScenario(), {}, 0, [](PlannerOptions& o) {
    o.add_margin_energy_fraction = 0;
    o.add_margin_s = 0;
    o.add_margin_time_fraction = 0;
    o.swap_margin_fraction = 0;
    o.wind_smoothing_s = 0;
  });
  const ClosedLoopRun with = FlyClosedLoop(ThrashingScenario());
  EXPECT_GT(without.metrics.max_goal_replan_flips, 2) << "the scenario does not thrash:\n"
                                                      << without.log;
  EXPECT_LE(with.metrics.max_goal_replan_flips, 2) << with.log;
}

// The mission targets over the seeds (field-demo 1-20, titan-huygens 1-10), on this loop without
// cameras or onboard science: the reserve held, at home (or the end-of-mission hold) at the end,
// no goal flipping more than twice. Each seed's figures are printed.
TEST(Targets, FieldDemoAndTitanSeedsKeepTheReserveEndHomeAndPlanStably) {
  for (const auto& [name, seeds] : {std::pair<const char*, int>{"field-demo", 20},
                                    std::pair<const char*, int>{"titan-huygens", 10}}) {
    for (int seed = 1; seed <= seeds; ++seed) {
      Scenario s = LoadScenario(name).value();
      s.seed = static_cast<std::uint64_t>(seed);
      const ClosedLoopRun run = FlyClosedLoop(s);
      std::printf(
          "%s seed %d: min soc %.3f (reserve %.2f), end %.1f m from home (tolerance %.0f), "
          "max flips %d, idle %.1f min, %d goals, safe mode %d\n",
          name, seed, run.min_soc, s.mission.energy_reserve_fraction, run.end_distance_from_home_m,
          s.mission.home_tolerance_m, run.metrics.max_goal_replan_flips,
          run.metrics.idle_s_with_requested_goals / 60, run.executed, run.safe_mode ? 1 : 0);
      EXPECT_FALSE(run.reserve_crossed_outside_safe_mode) << name << " seed " << seed;
      EXPECT_GE(run.min_soc, s.mission.energy_reserve_fraction) << name << " seed " << seed;
      EXPECT_LE(run.end_distance_from_home_m, s.mission.home_tolerance_m)
          << name << " seed " << seed;
      EXPECT_LE(run.metrics.max_goal_replan_flips, 2)
          << name << " seed " << seed << ": " << run.metrics.most_flipped_goal << "\n"
          << run.log;
    }
  }
}

// Opportunistic goals as onboard science raises them: one every few minutes of the mission's
// first third, anywhere over the ground the ground goals span (and a margin around it), each a
// detour that may take the aerobot far upwind of home. Seeded.
std::vector<ObservationGoal> OnboardGoalStream(const Scenario& s, std::uint64_t seed) {
  const LocalFrame frame(s.origin, s.body);
  const auto ground = ParseGoalFile(s.mission.goals_yaml, s.source).value();
  Eigen::Vector2d lo = frame.ToEnu(s.mission.home).head<2>(), hi = lo;
  for (const ObservationGoal& g : ground) {
    lo = lo.cwiseMin(frame.ToEnu(g.target).head<2>());
    hi = hi.cwiseMax(frame.ToEnu(g.target).head<2>());
  }
  const Eigen::Vector2d pad = 0.3 * (hi - lo) + Eigen::Vector2d(300, 300);
  lo -= pad;
  hi += pad;
  Rng rng(seed * 7919 + 17);
  std::vector<ObservationGoal> goals;
  for (int i = 0; i < 6; ++i) {
    ObservationGoal g;
    g.id = "onboard-" + std::to_string(i + 1);
    g.origin = GoalOrigin::kOnboard;
    g.priority = rng.Uniform(3, 6);
    g.tolerance_m = rng.Uniform(40, 110);
    const Eigen::Vector3d at(rng.Uniform(lo.x(), hi.x()), rng.Uniform(lo.y(), hi.y()), 0);
    g.target = frame.ToGeo(at);
    g.target.alt_m = 0;
    g.received_at_s = rng.Uniform(0.05, 0.35) * s.duration_s;
    g.storage_bytes = 4e6;
    goals.push_back(g);
  }
  return goals;
}

TEST(Reserve, IsHeldWhileOnboardGoalsLureTheAerobotAway) {
  for (const auto& [name, seeds] : {std::pair<const char*, int>{"field-demo", 20},
                                    std::pair<const char*, int>{"titan-huygens", 10}}) {
    for (int seed = 1; seed <= seeds; ++seed) {
      Scenario s = LoadScenario(name).value();
      s.seed = static_cast<std::uint64_t>(seed);
      ClosedLoopFaults f;
      f.goals_during_flight = OnboardGoalStream(s, s.seed);
      const ClosedLoopRun run = FlyClosedLoop(s, f);
      std::printf(
          "%s seed %d: min soc %.3f (reserve %.2f), end %.1f m from home, %d goals, safe mode %d, "
          "projected %.1f Wh at t=%.0f, flown %.1f Wh\n",
          name, seed, run.min_soc, s.mission.energy_reserve_fraction, run.end_distance_from_home_m,
          run.executed, run.safe_mode ? 1 : 0, run.projected_end_wh, run.projection_made_s,
          run.true_end_wh);
      EXPECT_GE(run.min_soc, s.mission.energy_reserve_fraction) << name << " seed " << seed;
      EXPECT_LE(run.end_distance_from_home_m, s.mission.home_tolerance_m)
          << name << " seed " << seed;
    }
  }
}

TEST(PlanStability, SameSeedGivesTheSamePlannerOutputs) {
  const ClosedLoopRun a = FlyClosedLoop(FieldDemo(9));
  const ClosedLoopRun b = FlyClosedLoop(FieldDemo(9));
  EXPECT_GT(a.log.size(), 100u);
  EXPECT_EQ(a.log, b.log);
}

}  // namespace
}  // namespace aeroasis
