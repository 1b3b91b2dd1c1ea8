#include "aeroasis/planning/timeline.hpp"

#include <cassert>
#include <utility>

namespace aeroasis {

ResourceTimeline::ResourceTimeline(std::string name, std::string unit, Limit kind, double limit)
    : name_(std::move(name)), unit_(std::move(unit)), kind_(kind), limit_(limit) {}

void ResourceTimeline::Record(MissionTime t, double value) {
  assert(past_.empty() || t >= past_.back().t);
  past_.push_back({t, value});
}

void ResourceTimeline::SetProjection(std::vector<TimelineSample> projected) {
  projected_ = std::move(projected);
}

std::optional<double> ResourceTimeline::current() const {
  if (past_.empty()) return std::nullopt;
  return past_.back().value;
}

std::optional<TimelineSample> ResourceTimeline::FirstViolation() const {
  // A hair of slack: projections are sums of many floating-point legs.
  constexpr double kSlack = 1e-6;
  for (const TimelineSample& s : projected_) {
    if (kind_ == Limit::kFloor ? s.value < limit_ - kSlack : s.value > limit_ + kSlack) return s;
  }
  return std::nullopt;
}

void StateTimeline::Record(MissionTime t, const GeoPoint& p) {
  assert(past_.empty() || t >= past_.back().t);
  past_.push_back({t, p});
}

void StateTimeline::SetProjection(std::vector<PositionSample> projected) {
  projected_ = std::move(projected);
}

std::optional<PositionSample> StateTimeline::current() const {
  if (past_.empty()) return std::nullopt;
  return past_.back();
}

}  // namespace aeroasis
