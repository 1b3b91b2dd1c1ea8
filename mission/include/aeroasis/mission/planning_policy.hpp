#pragma once
// How a mission plans: a strategy the onboard loop is given. The continuous planner is the onboard
// system; the static and oracle policies are its baselines in a campaign. A policy decides when
// the planner steps and which wind a plan is made with; only the oracle has a window on the
// world beyond the onboard sensors (WorldKnowledge), and nothing else in the loop reads truth.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/planning_policy.hpp"

namespace aeroasis {

// What the oracle knows that the aerobot cannot: the true wind ahead.
class WorldKnowledge {
 public:
  virtual ~WorldKnowledge() = default;
  // The true mean wind (east, north; m/s) over [from_s, to_s] at the aerobot's true position and
  // over the goals' places (local ENU, metres).
  virtual Eigen::Vector2d MeanWindAhead(const std::vector<Eigen::Vector2d>& places_en_m,
                                        MissionTime from_s, MissionTime to_s) const = 0;
};

class PlanningStrategy {
 public:
  virtual ~PlanningStrategy() = default;
  virtual PlanningPolicy policy() const = 0;
  // True: the first plan goes to the executive whole and is flown without replanning.
  virtual bool open_loop() const = 0;
  // Whether the planner steps now: `update` when something changed the plan's inputs (a goal, an
  // activity's end, a fault), `interval` at each planner interval, `planned` once a plan exists.
  virtual bool PlannerDue(bool update, bool interval, bool planned) const = 0;
  // The wind (east, north; m/s) the plan about to be made at `t` is made with; none: the
  // navigation filter's estimate, as the executive reports it.
  virtual std::optional<Eigen::Vector2d> PlanningWind(
      MissionTime t, const std::vector<Eigen::Vector2d>& goal_places_en_m,
      MissionTime end_s) const = 0;
};

std::unique_ptr<PlanningStrategy> MakeContinuousStrategy();
// `forecast_wind_en_mps`: the wind the ground forecast for the mission.
std::unique_ptr<PlanningStrategy> MakeStaticStrategy(Eigen::Vector2d forecast_wind_en_mps);
// `world` must outlive the strategy.
std::unique_ptr<PlanningStrategy> MakeOracleStrategy(const WorldKnowledge& world);

}  // namespace aeroasis
