#include <fmt/format.h>

#include "aeroasis/mission/mission.hpp"
#include "aeroasis/mission/scenario_planner_options.hpp"

namespace aeroasis {

const ParameterTable<MissionOptions>& MissionOptions::Parameters() {
  using R = ParameterRange;
  using M = MissionOptions;
  static const ParameterTable<MissionOptions> table({
      {"out_dir", &M::out_dir, {}, "", "output folder; empty: nothing is written"},
      {"realtime", &M::realtime, {}, "", "pace the simulated clock to the wall clock"},
      {"progress", &M::progress, {}, "", "a progress line every tenth of the mission"},
      {"gps_outage_at_s", &M::gps_outage_at_s, R::AtLeast(0), "s", "fault: a GPS outage from"},
      {"gps_outage_s", &M::gps_outage_s, R::AtLeast(0), "s", "fault: the outage's length; 0: none"},
      {"battery_loss_at_s", &M::battery_loss_at_s, R::AtLeast(0), "s",
       "fault: the battery loses capacity at"},
      {"battery_loss_fraction", &M::battery_loss_fraction, R::Closed(0, 1), "",
       "fault: the share of capacity lost; 0: none"},
      {"camera_failure_at_s", &M::camera_failure_at_s, R::AtLeast(0), "s",
       "fault: the failed cameras give no frames from"},
      {"camera_failure_s", &M::camera_failure_s, R::AtLeast(0).WithInfinity(), "s",
       "fault: for this long (infinity: for good; 0: none)"},
      {"gust_at_s", &M::gust_at_s, R::AtLeast(0), "s", "fault: a gust from"},
      {"gust_s", &M::gust_s, R::AtLeast(0), "s", "fault: the gust's length; 0: none"},
      {"gust_speed_mps", &M::gust_speed_mps, R::Closed(0, 100), "m/s", "fault: the gust's speed"},
      {"gust_from_deg", &M::gust_from_deg, R::Closed(0, 360), "deg",
       "fault: the gust's direction; none: the scenario wind's"},
      {"storage_full_at_s", &M::storage_full_at_s, R::AtLeast(0), "s",
       "fault: the store is full from; none: never"},
      {"onboard_priority_per_value", &M::onboard_priority_per_value, R::OpenClosed(0, 1e3), "",
       "an onboard goal's planner priority per unit of its site's value"},
      {"onboard_goal_storage_bytes", &M::onboard_goal_storage_bytes, R::Above(0), "bytes",
       "storage an onboard goal's products take in the plan"},
      {"onboard_survey_duration_s", &M::onboard_survey_duration_s, R::OpenClosed(0, 3600), "s",
       "a low-altitude survey raised onboard holds over its site this long"},
      {"onboard_tolerance_extent_fraction", &M::onboard_tolerance_extent_fraction, R::Closed(0, 10),
       "", "an onboard goal's tolerance, of its site's extent"},
      {"onboard_min_tolerance_m", &M::onboard_min_tolerance_m, R::OpenClosed(0, 1e5), "m",
       "smallest tolerance of an onboard goal"},
      {"onboard_max_tolerance_m", &M::onboard_max_tolerance_m, R::OpenClosed(0, 1e5), "m",
       "largest tolerance of an onboard goal"},
      {"arrival_surprise_s", &M::arrival_surprise_s, R::Closed(0, 3600), "s",
       "a capture this far from its first predicted arrival is early or late"},
      {"science_latency_s", &M::science_latency_s, R::Closed(0, 3600), "s",
       "a frame's analysis is used this long after its capture"},
  });
  return table;
}

Status MissionOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  if (onboard_min_tolerance_m > onboard_max_tolerance_m) {
    return Fail(
        fmt::format("{}.onboard_max_tolerance_m: expected >= onboard_min_tolerance_m ({}), "
                    "got {}",
                    source, onboard_min_tolerance_m, onboard_max_tolerance_m));
  }
  if (Status s = executive.Validate(fmt::format("{}.executive", source)); !s) return s;
  return science.Validate(fmt::format("{}.science", source));
}

std::string MissionOptions::Describe() const {
  return fmt::format("{}\n  executive: {}\n  science: {}", Parameters().Describe(*this),
                     executive.Describe(), science.Describe());
}

std::string DescribeMissionOptions(const Scenario& scenario, const MissionOptions& options) {
  return fmt::format("mission: {}\nplanner: {}", options.Describe(),
                     PlannerOptionsForScenario(scenario).Describe());
}

}  // namespace aeroasis
