// `aeroasis fly` on the embedded field-demo scenario, asserted from what it writes: the paper's
// field demonstration storyline in events.jsonl, the summary, determinism, and a GPS dropout.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/mission_events.hpp"
#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::ReadEvents;
using testing::RunCli;

std::string ReadText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::optional<nlohmann::json> FirstEvent(const std::vector<nlohmann::json>& events,
                                         const std::string& type, const std::string& id = "") {
  for (const auto& e : events) {
    if (e["type"] == type && (id.empty() || e.value("id", "") == id)) return e;
  }
  return std::nullopt;
}

// One full field-demo mission (about a minute), checked as the paper's field demonstration. One
// test, not one per check: ctest runs every test in a process of its own.
void CheckRunsAndSaysWhereTheReportIs(const fs::path& dir, const testing::CliRun& run) {
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find((dir / "report.html").string()), std::string::npos) << run.output;
  EXPECT_TRUE(fs::exists(dir / "report.html"));
  EXPECT_TRUE(fs::exists(dir / "store" / "catalog.sqlite"));
}

void CheckDownwindGoalArrivesEarlyAndIsCapturedWithinTolerance(
    const std::vector<nlohmann::json>& events) {
  const auto capture = FirstEvent(events, "capture", "ground-goal-1");
  ASSERT_TRUE(capture) << "no capture of ground-goal-1";
  EXPECT_EQ((*capture)["arrival"], "early") << capture->dump();
  EXPECT_LT((*capture)["t"].get<double>(), (*capture)["first_eta"].get<double>() - 30);
  EXPECT_LE((*capture)["miss_distance_m"].get<double>(), (*capture)["tolerance_m"].get<double>());
  // The early arrival was seen coming: the planner revised the goal's ETA earlier.
  bool revised_earlier = false;
  for (const auto& e : events) {
    if (e["type"] == "eta_revised" && e["id"] == "ground-goal-1" &&
        e["new_eta"].get<double>() < e["old_eta"].get<double>()) {
      revised_earlier = true;
    }
  }
  EXPECT_TRUE(revised_earlier);
}

void CheckUpwindGoalTakesLongerAndTheExecutiveWaitsUntilClose(
    const std::vector<nlohmann::json>& events) {
  const auto first = FirstEvent(events, "capture", "ground-goal-1");
  const auto second = FirstEvent(events, "capture", "ground-goal-2");
  ASSERT_TRUE(first && second);
  EXPECT_GT((*second)["t"].get<double>(), (*first)["t"].get<double>());
  EXPECT_EQ((*second)["arrival"], "late") << second->dump();
  EXPECT_LE((*second)["miss_distance_m"].get<double>(), (*second)["tolerance_m"].get<double>());
}

void CheckOnboardRequestFromAnalysisIsAddedAndAchievedAfterTheSecondGoal(
    const std::vector<nlohmann::json>& events) {
  const auto second = FirstEvent(events, "capture", "ground-goal-2");
  ASSERT_TRUE(second);
  std::vector<nlohmann::json> requests;
  for (const auto& e : events) {
    if (e["type"] == "opportunistic_request") requests.push_back(e);
  }
  ASSERT_FALSE(requests.empty()) << "onboard analysis raised no request";
  bool achieved_after_second = false;
  for (const auto& r : requests) {
    EXPECT_FALSE(r["signature"].get<std::string>().empty());
    const std::string id = r["id"];
    // Raised while flying the second leg, from imagery, and added to the plan.
    const auto pending = [&] {
      for (const auto& e : events) {
        if (e["type"] == "observation_state" && e["id"] == id && e["to"] == "pending") return true;
      }
      return false;
    }();
    const auto capture = FirstEvent(events, "capture", id);
    if (pending && capture && (*capture)["t"].get<double>() > (*second)["t"].get<double>() &&
        (*capture)["miss_distance_m"].get<double>() <= (*capture)["tolerance_m"].get<double>()) {
      achieved_after_second = true;
    }
  }
  EXPECT_TRUE(achieved_after_second);
}

void CheckEveryTransitionHasAReasonAndEventsHaveTimeAndType(
    const std::vector<nlohmann::json>& events) {
  int transitions = 0;
  for (const auto& e : events) {
    ASSERT_TRUE(e.contains("t") && e.contains("type")) << e.dump();
    if (e["type"] == "observation_state") {
      ++transitions;
      EXPECT_FALSE(e["reason"].get<std::string>().empty()) << e.dump();
      EXPECT_TRUE(e.contains("from") && e.contains("to") && e.contains("id"));
    }
    if (e["type"] == "plan_updated") {
      EXPECT_TRUE(e.contains("score") && e.contains("activities") && e.contains("planning_ms"));
    }
  }
  EXPECT_GT(transitions, 4);
}

void CheckSummaryReportsEveryGoalAndTheFigures(const fs::path& dir) {
  const auto summary = nlohmann::json::parse(ReadText(dir / "summary.json"));
  for (const char* key : {"scenario", "seed", "mission_s", "wall_s", "goals", "science_value",
                          "energy_used_wh", "distance_m", "downlinked_bytes"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_EQ(summary["scenario"], "field-demo");
  EXPECT_DOUBLE_EQ(summary["mission_s"].get<double>(), 3600.0);
  int ground_executed = 0;
  for (const auto& g : summary["goals"]) {
    for (const char* key :
         {"id", "origin", "priority", "state", "captured_at", "miss_distance_m"}) {
      EXPECT_TRUE(g.contains(key)) << key;
    }
    if (g["origin"] == "ground" && g["state"] == "executed") ++ground_executed;
  }
  EXPECT_EQ(ground_executed, 2);
  EXPECT_GT(summary["science_value"].get<double>(), 20.0);  // both ground goals and more
  // The reserve held, home at the end, stable plans, idle time counted.
  EXPECT_EQ(summary["reserve_violations"], 0) << "min soc " << summary["min_battery_soc"];
  EXPECT_GE(summary["min_battery_soc"].get<double>(),
            summary["energy_reserve_fraction"].get<double>());
  EXPECT_EQ(summary["end_of_mission"], "return-home");
  EXPECT_LE(summary["end_distance_from_home_m"].get<double>(),
            summary["home_tolerance_m"].get<double>());
  EXPECT_LE(summary["max_goal_replan_flips"].get<int>(), 2);
  EXPECT_TRUE(summary.contains("idle_minutes_with_requested_goals"));
  EXPECT_GT(summary["downlinked_bytes"].get<double>(), 0.0);
}

TEST(FieldDemoMission, FliesThePapersFieldDemonstration) {
  const testing::UniqueTempDir tmp("fly_field_demo");
  const fs::path dir = tmp / "out";
  const testing::CliRun run = RunCli("fly --out " + dir.string());
  CheckRunsAndSaysWhereTheReportIs(dir, run);
  if (::testing::Test::HasFatalFailure()) return;
  const std::vector<nlohmann::json> events = ReadEvents(dir / "events.jsonl");
  {
    SCOPED_TRACE("DownwindGoalArrivesEarlyAndIsCapturedWithinTolerance");
    CheckDownwindGoalArrivesEarlyAndIsCapturedWithinTolerance(events);
  }
  {
    SCOPED_TRACE("UpwindGoalTakesLongerAndTheExecutiveWaitsUntilClose");
    CheckUpwindGoalTakesLongerAndTheExecutiveWaitsUntilClose(events);
  }
  {
    SCOPED_TRACE("OnboardRequestFromAnalysisIsAddedAndAchievedAfterTheSecondGoal");
    CheckOnboardRequestFromAnalysisIsAddedAndAchievedAfterTheSecondGoal(events);
  }
  {
    SCOPED_TRACE("EveryTransitionHasAReasonAndEventsHaveTimeAndType");
    CheckEveryTransitionHasAReasonAndEventsHaveTimeAndType(events);
  }
  {
    SCOPED_TRACE("SummaryReportsEveryGoalAndTheFigures");
    CheckSummaryReportsEveryGoalAndTheFigures(dir);
  }
}

TEST(FlyCommand, SameSeedGivesTheSameEventsByteForByte) {
  const testing::UniqueTempDir tmp("fly_same_seed");
  const fs::path a = tmp / "a";
  const fs::path b = tmp / "b";
  for (const fs::path& d : {a, b}) {
    const auto r = RunCli("fly --duration 240 --seed 3 --out " + d.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  const std::string first = ReadText(a / "events.jsonl");
  EXPECT_GT(first.size(), 1000u);
  EXPECT_EQ(first, ReadText(b / "events.jsonl"));
}

TEST(FlyCommand, SurvivesAGpsDropoutOnImageBasedNavigation) {
  const testing::UniqueTempDir tmp("fly_gps_dropout");
  const fs::path d = tmp / "out";
  // GPS lost from t=30 s for ten minutes: the first goal is flown to and imaged on IBME.
  const auto r =
      RunCli("fly --duration 600 --gps-outage-at 30 --gps-outage 600 --out " + d.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto events = ReadEvents(d / "events.jsonl");
  ASSERT_TRUE(FirstEvent(events, "fault"));
  const auto capture = FirstEvent(events, "capture", "ground-goal-1");
  ASSERT_TRUE(capture) << "ground-goal-1 not captured during the outage";
  EXPECT_LE((*capture)["miss_distance_m"].get<double>(), (*capture)["tolerance_m"].get<double>());
  const auto summary = nlohmann::json::parse(ReadText(d / "summary.json"));
  EXPECT_EQ(summary["reserve_violations"], 0) << "min soc " << summary["min_battery_soc"];
}

// Six ground goals around the field; a cell fails early on. No science: the nav camera and the
// planner are what this is about.
constexpr const char* kBatteryLossScenario = R"(name: battery-loss
description: field aerobot, six goals, a battery cell fails
vehicle: jpl-field-aerobot
seed: 7
duration_s: 2400
nav_frame_interval_s: 3.0
origin: {lat_deg: 34.5975, lon_deg: -117.3830, alt_m: 850}
start: {alt_m: 1250, heading_deg: 90, airspeed_mps: 7}
terrain: {source: generated, style: mojave, seed: 11, extent_m: 5000, resolution_m: 4.0,
          base_elevation_m: 850, relief_m: 25}
wind: {mean_speed_mps: 3.0, from_direction_deg: 265, gust_stddev_mps: 0.5, gust_timescale_s: 25}
sensors: {gps_noise_m: 1.5, gps_dropout_rate_per_s: 0}
cameras:
  navigation: {width_px: 320, height_px: 240, hfov_deg: 50, channels: 1, noise_stddev: 2}
  science: {width_px: 320, height_px: 240, hfov_deg: 75, channels: 3, noise_stddev: 2}
goals:
  - {id: east, lat_deg: 34.5975, lon_deg: -117.3612, priority: 9, tolerance_m: 40}
  - {id: north-east, lat_deg: 34.6131, lon_deg: -117.3721, priority: 3, tolerance_m: 40}
  - {id: north-west, lat_deg: 34.6131, lon_deg: -117.3939, priority: 8, tolerance_m: 40}
  - {id: west, lat_deg: 34.5975, lon_deg: -117.4048, priority: 2, tolerance_m: 40}
  - {id: south-west, lat_deg: 34.5819, lon_deg: -117.3939, priority: 7, tolerance_m: 40}
  - {id: south-east, lat_deg: 34.5819, lon_deg: -117.3721, priority: 4, tolerance_m: 40}
mission:
  energy_reserve_fraction: 0.15
  land_on_reserve: true
  airspeed_mps: 10
  planner_interval_s: 10
)";

// A cell fails at 300 s taking 45 % of the capacity: with the return home and the hold to the
// end, the reserve is out of reach even with no goal. The autonomy says so (a fault and a
// safe_mode event), sheds every goal, flies home, and is home at the end.
TEST(FlyCommand, ABatteryLossThatCannotBeMetEntersSafeModeAndFliesHome) {
  const testing::UniqueTempDir tmp("fly_battery_loss");
  const fs::path d = tmp / "out";
  fs::create_directories(d);
  const fs::path scenario = d / "battery-loss.yaml";
  std::ofstream(scenario) << kBatteryLossScenario;
  const auto r = RunCli("fly --scenario " + scenario.string() +
                        " --battery-loss-at 300 --battery-loss 0.45 --out " + (d / "out").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto events = ReadEvents(d / "out" / "events.jsonl");
  const auto loss = FirstEvent(events, "fault");
  ASSERT_TRUE(loss);
  ASSERT_EQ((*loss)["what"], "battery loss");
  const auto safe = FirstEvent(events, "safe_mode");
  ASSERT_TRUE(safe) << "no safe_mode event";
  const double safe_t = (*safe)["t"].get<double>();
  EXPECT_GE(safe_t, (*loss)["t"].get<double>());
  EXPECT_NE((*safe)["reason"].get<std::string>().find("Wh"), std::string::npos) << safe->dump();
  bool fault_said_so = false;
  for (const auto& e : events) {
    if (e["type"] == "fault" && e["what"] == "energy reserve unreachable" &&
        e["t"].get<double>() == safe_t) {
      fault_said_so = true;
    }
    // Nothing is observed after it.
    if (e["type"] == "capture") {
      EXPECT_LT(e["t"].get<double>(), safe_t) << e.dump();
    }
  }
  EXPECT_TRUE(fault_said_so);
  const auto summary = nlohmann::json::parse(ReadText(d / "out" / "summary.json"));
  EXPECT_TRUE(summary["safe_mode"].get<bool>());
  // The loss leaves less than even the plan with no goal needs: safe mode sheds everything and
  // flies home, and where holding there to the end would still cross the reserve the aerobot
  // lands at it: the true charge never goes below the reserve.
  EXPECT_GE(summary["min_battery_soc"].get<double>(),
            summary["energy_reserve_fraction"].get<double>());
  EXPECT_EQ(summary["reserve_violations"], 0);
  EXPECT_LE(summary["end_distance_from_home_m"].get<double>(),
            summary["home_tolerance_m"].get<double>());
}

TEST(FlyCommand, RejectsAnUnknownScenarioNamingIt) {
  const auto r = RunCli("fly --scenario no-such-mission --out /tmp/aeroasis_fly_unknown");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("no-such-mission"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace aeroasis
