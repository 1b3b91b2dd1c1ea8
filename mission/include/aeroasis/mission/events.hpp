#pragma once
// The mission's events: one type per thing that happens onboard, written through an EventSink.
// `events.jsonl` (JsonlEventSink) is one JSON object a line, {"t", "type", fields...}, as the
// project README documents; MemoryEventSink keeps the typed records (tests, the report).
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/event_log.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

// A goal reaches the planner: from the ground (at start or by uplink) or from onboard analysis.
struct GoalReceivedEvent {
  std::string id;
  std::string origin;  // "ground" | "onboard"
  std::string kind;
  double priority = 0;
  double lat_deg = 0;
  double lon_deg = 0;
  double tolerance_m = 0;
  std::string signature;  // onboard goals: what raised it; empty: none
};

// An observation's lifecycle step (requested, pending, committed, executed, failed...).
struct ObservationStateEvent {
  std::string id;
  std::string from;
  std::string to;
  std::string reason;
};

struct PlanUpdatedEvent {
  double score = 0;
  std::vector<std::string> activities;  // the observations in plan order
  std::string ends_with;                // "return-home" | "hold"
  double end_energy_wh = 0;
  int iterations = 0;
  double planning_ms = 0;  // modelled flight-computer time of the iterations
};

struct EtaRevisedEvent {
  std::string id;
  double old_eta = 0;
  double new_eta = 0;
};

struct CommitEvent {
  std::string id;
  std::string kind;
};

struct RescindEvent {
  std::string id;
  bool honoured = false;
  std::string reason;
  std::string reply;
};

struct ActivityStatusEvent {
  std::string id;
  std::string state;
  std::string reason;  // empty: none
  std::optional<double> estimated_miss_distance_m;
};

// The first image of an observation goal.
struct CaptureEvent {
  std::string id;
  double miss_distance_m = 0;  // true horizontal miss
  double tolerance_m = 0;
  std::optional<double> first_eta;  // the plan's first predicted arrival
  std::string arrival;              // "early" | "late" | "on_time"; empty with no first_eta
};

// A later image of a low-altitude survey.
struct SurveyImageEvent {
  std::string id;
  double miss_distance_m = 0;
  double alt_m = 0;
};

struct SondeEvent {
  std::string id;
  double miss_distance_m = 0;
  double tolerance_m = 0;
  double landing_lat_deg = 0;
  double landing_lon_deg = 0;
  double descent_s = 0;
  double surface_elevation_m = 0;
  std::string product;  // the stored product's id; empty: not stored (a fault says why)
};

// Onboard analysis of one science frame.
struct ScienceFrameEvent {
  std::string id;
  double captured_at = 0;
  bool bad_data = false;
  double novelty = 0;
  double value = 0;
  int products = 0;
  std::map<std::string, int> located_regions;
  std::string signature;  // the best-matching signature; empty: none
  double match_score = 0;
};

// A site analysis selected, raised as an onboard goal.
struct OpportunisticRequestEvent {
  std::string id;
  std::string signature;
  double value = 0;
  std::string kind;
  double lat_deg = 0;
  double lon_deg = 0;
  int support = 0;  // matches in the site's cluster
};

struct DownlinkEvent {
  std::int64_t pass = 0;
  std::uint64_t bytes = 0;
  std::uint64_t products = 0;
  std::uint64_t budget_bytes = 0;
  std::int64_t deferred = 0;
  double end_s = 0;
  std::optional<double> planned_bytes;  // what the plan's downlink activity expected
};

// A signed uplink message accepted.
struct UplinkEvent {
  std::string file;
  std::uint64_t sequence = 0;
  std::string kind;
  double effective_at_s = 0;
};

// Something went wrong or was injected; the mission goes on.
struct FaultEvent {
  std::string what;
  std::string reason;  // empty: none
  // Figures some faults carry.
  std::optional<double> duration_s;
  std::optional<double> fraction_of_capacity;
  std::optional<double> battery_soc;
  std::optional<double> energy_wh;
  std::optional<double> needed_wh;
  std::string file;                           // uplink rejections: the message
  std::string rejection;                      // uplink rejections: why, by name
  std::string id;                             // refused science products: the frame's product id
  std::vector<std::string> cameras;           // camera failures: which
  std::optional<bool> for_good;               // camera failures: never to come back
  std::optional<double> speed_mps;            // gusts
  std::optional<double> from_deg;             // gusts: meteorological, the direction it blows from
  std::optional<double> max_airspeed_mps;     // gusts: the vehicle's, for comparison
  std::optional<std::uint64_t> stored_bytes;  // storage full: what the store holds
};

// A fault that ended: a camera giving frames again after `failed_captures` failed ones.
struct FaultClearedEvent {
  std::string what;
  int failed_captures = 0;
};

// A requested goal the plan leaves out: which resource, short by how much.
struct NotScheduledEvent {
  std::string id;
  std::string resource;
  double short_by = 0;
  std::string unit;
  std::string reason;
};

// The reserve is out of reach even with no goal: every goal shed, flying home or holding.
struct SafeModeEvent {
  std::string activity;
  std::string reason;
  double energy_wh = 0;
  double needed_wh = 0;
};

// The reserve within reach again with the exit margin (the winds eased): goals are planned again.
struct SafeModeExitedEvent {
  std::string reason;
  double energy_wh = 0;
  double needed_wh = 0;
};

using MissionEvent =
    std::variant<GoalReceivedEvent, ObservationStateEvent, PlanUpdatedEvent, EtaRevisedEvent,
                 CommitEvent, RescindEvent, ActivityStatusEvent, CaptureEvent, SurveyImageEvent,
                 SondeEvent, ScienceFrameEvent, OpportunisticRequestEvent, DownlinkEvent,
                 UplinkEvent, FaultEvent, FaultClearedEvent, NotScheduledEvent, SafeModeEvent,
                 SafeModeExitedEvent>;

// The `type` of an event in events.jsonl ("goal_received", "fault", ...).
const char* EventTypeName(const MissionEvent& event);
// The event's fields as events.jsonl writes them (without `t` and `type`).
nlohmann::json EventFields(const MissionEvent& event);

struct EventRecord {
  MissionTime t = 0;
  MissionEvent event;
};
// {"t", "type", fields...}: one line of events.jsonl.
nlohmann::json EventJson(const EventRecord& record);

// Where the mission's events go. Write is called on the flight loop's thread only.
class EventSink {
 public:
  virtual ~EventSink() = default;
  virtual void Write(const EventRecord& record) = 0;
};

// events.jsonl: each line flushed as written, so a run cut short keeps every event up to the cut.
class JsonlEventSink final : public EventSink {
 public:
  static Result<std::unique_ptr<JsonlEventSink>> Open(const std::string& path);
  void Write(const EventRecord& record) override;

 private:
  explicit JsonlEventSink(EventLog log) : log_(std::move(log)) {}
  EventLog log_;
};

// Keeps every record in memory, in order.
class MemoryEventSink final : public EventSink {
 public:
  void Write(const EventRecord& record) override { records_.push_back(record); }
  const std::vector<EventRecord>& records() const { return records_; }
  // The records of one event type, in order.
  template <typename Event>
  std::vector<Event> Of() const {
    std::vector<Event> out;
    for (const EventRecord& r : records_) {
      if (const auto* e = std::get_if<Event>(&r.event)) out.push_back(*e);
    }
    return out;
  }

 private:
  std::vector<EventRecord> records_;
};

}  // namespace aeroasis
