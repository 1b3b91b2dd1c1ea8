#include "aeroasis/mission/events.hpp"

#include <type_traits>

namespace aeroasis {
namespace {

template <typename T>
inline constexpr bool kAlwaysFalse = false;

void PutIf(nlohmann::json& j, const char* key, const std::optional<double>& v) {
  if (v) j[key] = *v;
}
void PutIf(nlohmann::json& j, const char* key, const std::string& v) {
  if (!v.empty()) j[key] = v;
}

}  // namespace

const char* EventTypeName(const MissionEvent& event) {
  return std::visit(
      [](const auto& e) -> const char* {
        using T = std::decay_t<decltype(e)>;
        if constexpr (std::is_same_v<T, GoalReceivedEvent>)
          return "goal_received";
        else if constexpr (std::is_same_v<T, ObservationStateEvent>)
          return "observation_state";
        else if constexpr (std::is_same_v<T, PlanUpdatedEvent>)
          return "plan_updated";
        else if constexpr (std::is_same_v<T, EtaRevisedEvent>)
          return "eta_revised";
        else if constexpr (std::is_same_v<T, CommitEvent>)
          return "commit";
        else if constexpr (std::is_same_v<T, RescindEvent>)
          return "rescind";
        else if constexpr (std::is_same_v<T, ActivityStatusEvent>)
          return "activity_status";
        else if constexpr (std::is_same_v<T, CaptureEvent>)
          return "capture";
        else if constexpr (std::is_same_v<T, SurveyImageEvent>)
          return "survey_image";
        else if constexpr (std::is_same_v<T, SondeEvent>)
          return "sonde";
        else if constexpr (std::is_same_v<T, ScienceFrameEvent>)
          return "science_frame";
        else if constexpr (std::is_same_v<T, OpportunisticRequestEvent>)
          return "opportunistic_request";
        else if constexpr (std::is_same_v<T, DownlinkEvent>)
          return "downlink";
        else if constexpr (std::is_same_v<T, UplinkEvent>)
          return "uplink";
        else if constexpr (std::is_same_v<T, FaultEvent>)
          return "fault";
        else if constexpr (std::is_same_v<T, FaultClearedEvent>)
          return "fault_cleared";
        else if constexpr (std::is_same_v<T, NotScheduledEvent>)
          return "not_scheduled";
        else if constexpr (std::is_same_v<T, SafeModeEvent>)
          return "safe_mode";
        else if constexpr (std::is_same_v<T, SafeModeExitedEvent>)
          return "safe_mode_exited";
        else
          static_assert(kAlwaysFalse<T>, "an event type without a name");
      },
      event);
}

nlohmann::json EventFields(const MissionEvent& event) {
  return std::visit(
      [](const auto& e) -> nlohmann::json {
        using T = std::decay_t<decltype(e)>;
        nlohmann::json j;
        if constexpr (std::is_same_v<T, GoalReceivedEvent>) {
          j = {{"id", e.id},
               {"origin", e.origin},
               {"kind", e.kind},
               {"priority", e.priority},
               {"lat_deg", e.lat_deg},
               {"lon_deg", e.lon_deg},
               {"tolerance_m", e.tolerance_m}};
          PutIf(j, "signature", e.signature);
        } else if constexpr (std::is_same_v<T, ObservationStateEvent>) {
          j = {{"id", e.id}, {"from", e.from}, {"to", e.to}, {"reason", e.reason}};
        } else if constexpr (std::is_same_v<T, PlanUpdatedEvent>) {
          j = {{"score", e.score},           {"activities", e.activities},
               {"ends_with", e.ends_with},   {"end_energy_wh", e.end_energy_wh},
               {"iterations", e.iterations}, {"planning_ms", e.planning_ms}};
        } else if constexpr (std::is_same_v<T, EtaRevisedEvent>) {
          j = {{"id", e.id}, {"old_eta", e.old_eta}, {"new_eta", e.new_eta}};
        } else if constexpr (std::is_same_v<T, CommitEvent>) {
          j = {{"id", e.id}, {"kind", e.kind}};
        } else if constexpr (std::is_same_v<T, RescindEvent>) {
          j = {{"id", e.id}, {"honoured", e.honoured}, {"reason", e.reason}, {"reply", e.reply}};
        } else if constexpr (std::is_same_v<T, ActivityStatusEvent>) {
          j = {{"id", e.id}, {"state", e.state}};
          PutIf(j, "reason", e.reason);
          PutIf(j, "estimated_miss_distance_m", e.estimated_miss_distance_m);
        } else if constexpr (std::is_same_v<T, CaptureEvent>) {
          j = {
              {"id", e.id}, {"miss_distance_m", e.miss_distance_m}, {"tolerance_m", e.tolerance_m}};
          PutIf(j, "first_eta", e.first_eta);
          PutIf(j, "arrival", e.arrival);
        } else if constexpr (std::is_same_v<T, SurveyImageEvent>) {
          j = {{"id", e.id}, {"miss_distance_m", e.miss_distance_m}, {"alt_m", e.alt_m}};
        } else if constexpr (std::is_same_v<T, SondeEvent>) {
          j = {{"id", e.id},
               {"miss_distance_m", e.miss_distance_m},
               {"tolerance_m", e.tolerance_m},
               {"landing_lat_deg", e.landing_lat_deg},
               {"landing_lon_deg", e.landing_lon_deg},
               {"descent_s", e.descent_s},
               {"surface_elevation_m", e.surface_elevation_m}};
          PutIf(j, "product", e.product);
        } else if constexpr (std::is_same_v<T, ScienceFrameEvent>) {
          j = {{"id", e.id},
               {"captured_at", e.captured_at},
               {"bad_data", e.bad_data},
               {"novelty", e.novelty},
               {"value", e.value},
               {"products", e.products},
               {"located_regions", e.located_regions}};
          if (!e.signature.empty()) {
            j["signature"] = e.signature;
            j["match_score"] = e.match_score;
          }
        } else if constexpr (std::is_same_v<T, OpportunisticRequestEvent>) {
          j = {{"id", e.id},          {"signature", e.signature}, {"value", e.value},
               {"kind", e.kind},      {"lat_deg", e.lat_deg},     {"lon_deg", e.lon_deg},
               {"support", e.support}};
        } else if constexpr (std::is_same_v<T, DownlinkEvent>) {
          j = {{"pass", e.pass},         {"bytes", e.bytes},
               {"products", e.products}, {"budget_bytes", e.budget_bytes},
               {"deferred", e.deferred}, {"end_s", e.end_s}};
          PutIf(j, "planned_bytes", e.planned_bytes);
        } else if constexpr (std::is_same_v<T, UplinkEvent>) {
          j = {{"file", e.file},
               {"sequence", e.sequence},
               {"kind", e.kind},
               {"effective_at_s", e.effective_at_s}};
        } else if constexpr (std::is_same_v<T, FaultEvent>) {
          j = {{"what", e.what}};
          PutIf(j, "reason", e.reason);
          PutIf(j, "duration_s", e.duration_s);
          PutIf(j, "fraction_of_capacity", e.fraction_of_capacity);
          PutIf(j, "battery_soc", e.battery_soc);
          PutIf(j, "energy_wh", e.energy_wh);
          PutIf(j, "needed_wh", e.needed_wh);
          PutIf(j, "file", e.file);
          PutIf(j, "rejection", e.rejection);
          PutIf(j, "id", e.id);
          if (!e.cameras.empty()) j["cameras"] = e.cameras;
          if (e.for_good) j["for_good"] = *e.for_good;
          PutIf(j, "speed_mps", e.speed_mps);
          PutIf(j, "from_deg", e.from_deg);
          PutIf(j, "max_airspeed_mps", e.max_airspeed_mps);
          if (e.stored_bytes) j["stored_bytes"] = *e.stored_bytes;
        } else if constexpr (std::is_same_v<T, FaultClearedEvent>) {
          j = {{"what", e.what}, {"failed_captures", e.failed_captures}};
        } else if constexpr (std::is_same_v<T, NotScheduledEvent>) {
          j = {{"id", e.id},
               {"resource", e.resource},
               {"short_by", e.short_by},
               {"unit", e.unit},
               {"reason", e.reason}};
        } else if constexpr (std::is_same_v<T, SafeModeEvent>) {
          j = {{"activity", e.activity},
               {"reason", e.reason},
               {"energy_wh", e.energy_wh},
               {"needed_wh", e.needed_wh}};
        } else if constexpr (std::is_same_v<T, SafeModeExitedEvent>) {
          j = {{"reason", e.reason}, {"energy_wh", e.energy_wh}, {"needed_wh", e.needed_wh}};
        } else {
          static_assert(kAlwaysFalse<T>, "an event type without fields");
        }
        return j;
      },
      event);
}

nlohmann::json EventJson(const EventRecord& record) {
  nlohmann::json line = {{"t", record.t}, {"type", EventTypeName(record.event)}};
  line.update(EventFields(record.event));
  return line;
}

Result<std::unique_ptr<JsonlEventSink>> JsonlEventSink::Open(const std::string& path) {
  auto log = EventLog::Open(path);
  if (!log) return tl::unexpected(log.error());
  return std::unique_ptr<JsonlEventSink>(new JsonlEventSink(std::move(*log)));
}

void JsonlEventSink::Write(const EventRecord& record) {
  log_.Write(record.t, EventTypeName(record.event), EventFields(record.event));
}

}  // namespace aeroasis
