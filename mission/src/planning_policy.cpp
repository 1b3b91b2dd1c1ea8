#include "aeroasis/mission/planning_policy.hpp"

#include <cassert>

namespace aeroasis {
namespace {

class ContinuousStrategy final : public PlanningStrategy {
 public:
  PlanningPolicy policy() const override { return PlanningPolicy::kContinuous; }
  bool open_loop() const override { return false; }
  bool PlannerDue(bool update, bool interval, bool /*planned*/) const override {
    return update || interval;
  }
  std::optional<Eigen::Vector2d> PlanningWind(MissionTime) const override { return std::nullopt; }
};

class StaticStrategy final : public PlanningStrategy {
 public:
  explicit StaticStrategy(Eigen::Vector2d forecast) : forecast_(forecast) {}
  PlanningPolicy policy() const override { return PlanningPolicy::kStatic; }
  bool open_loop() const override { return true; }
  bool PlannerDue(bool, bool, bool planned) const override { return !planned; }
  // The filter's estimate has not converged at the start; the forecast is what a ground team
  // planning once would use.
  std::optional<Eigen::Vector2d> PlanningWind(MissionTime) const override { return forecast_; }

 private:
  Eigen::Vector2d forecast_;
};

class OracleStrategy final : public PlanningStrategy {
 public:
  explicit OracleStrategy(const WorldKnowledge& world) : world_(world) {}
  PlanningPolicy policy() const override { return PlanningPolicy::kOracle; }
  bool open_loop() const override { return false; }
  bool PlannerDue(bool update, bool interval, bool /*planned*/) const override {
    return update || interval;
  }
  // The planner is told the winds along each leg and where it will hold (the outlook), so the
  // executive's estimate is not overridden.
  std::optional<Eigen::Vector2d> PlanningWind(MissionTime) const override { return std::nullopt; }
  const WindOutlook* outlook() const override { return &world_; }

 private:
  const WorldKnowledge& world_;
};

}  // namespace

std::unique_ptr<PlanningStrategy> MakeContinuousStrategy() {
  return std::make_unique<ContinuousStrategy>();
}
std::unique_ptr<PlanningStrategy> MakeStaticStrategy(Eigen::Vector2d forecast_wind_en_mps) {
  return std::make_unique<StaticStrategy>(forecast_wind_en_mps);
}
std::unique_ptr<PlanningStrategy> MakeOracleStrategy(const WorldKnowledge& world) {
  return std::make_unique<OracleStrategy>(world);
}

}  // namespace aeroasis
