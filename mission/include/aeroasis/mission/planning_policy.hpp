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
#include "aeroasis/planning/wind_outlook.hpp"

namespace aeroasis {

// What the oracle knows that the aerobot cannot: the true winds ahead, along each leg and where it
// will hold station, in the form the planner is told them.
using WorldKnowledge = WindOutlook;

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
  virtual std::optional<Eigen::Vector2d> PlanningWind(MissionTime t) const = 0;
  // The winds the planner is told instead of estimating them (the oracle's); null: none.
  virtual const WindOutlook* outlook() const { return nullptr; }
};

std::unique_ptr<PlanningStrategy> MakeContinuousStrategy();
// `forecast_wind_en_mps`: the wind the ground forecast for the mission.
std::unique_ptr<PlanningStrategy> MakeStaticStrategy(Eigen::Vector2d forecast_wind_en_mps);
// `world` must outlive the strategy.
std::unique_ptr<PlanningStrategy> MakeOracleStrategy(const WorldKnowledge& world);

}  // namespace aeroasis
