#pragma once
// Timelines of the plan: what was (recorded from the executive's updates), what is, and what the
// current plan projects. One per state variable (position) or resource (energy, storage).
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"

namespace aeroasis {

struct TimelineSample {
  MissionTime t = 0;
  double value = 0;
};

// A resource level over time (energy in Wh, storage in bytes) with the limit it must respect.
class ResourceTimeline {
 public:
  enum class Limit {
    kFloor,    // depletable: must stay at or above the limit (the energy reserve)
    kCeiling,  // fillable: must stay at or below the limit (the storage capacity)
  };
  ResourceTimeline(std::string name, std::string unit, Limit kind, double limit);

  void Record(MissionTime t, double value);  // a measured value (past and current)
  void SetProjection(
      std::vector<TimelineSample> projected);  // from the current plan, in time order

  const std::string& name() const { return name_; }
  const std::string& unit() const { return unit_; }
  double limit() const { return limit_; }
  Limit limit_kind() const { return kind_; }
  std::optional<double> current() const;
  const std::vector<TimelineSample>& past() const { return past_; }
  const std::vector<TimelineSample>& projected() const { return projected_; }
  // The first projected sample that breaks the limit, if any.
  std::optional<TimelineSample> FirstViolation() const;

 private:
  std::string name_, unit_;
  Limit kind_;
  double limit_;
  std::vector<TimelineSample> past_;
  std::vector<TimelineSample> projected_;
};

struct PositionSample {
  MissionTime t = 0;
  GeoPoint position;
};

// The vehicle's position: flown track (from state updates) and the projected track of the plan.
class StateTimeline {
 public:
  void Record(MissionTime t, const GeoPoint& p);
  void SetProjection(std::vector<PositionSample> projected);
  const std::vector<PositionSample>& past() const { return past_; }
  const std::vector<PositionSample>& projected() const { return projected_; }
  std::optional<PositionSample> current() const;

 private:
  std::vector<PositionSample> past_;
  std::vector<PositionSample> projected_;
};

}  // namespace aeroasis
