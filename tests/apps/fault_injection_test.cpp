// `aeroasis fly` under the injected faults -- a camera failure, a gust above the
// maximum airspeed, a full product store -- asserted from what the mission wrote: it flies on and
// exits 0, the fault is logged, nothing is lost or acknowledged that did not happen, and the
// energy reserve holds. Each is a short flight of field-demo (a few seconds of CPU).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "aeroasis/data/product_store.hpp"
#include "common/mission_events.hpp"
#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::ReadEvents;
using testing::ReadJsonFile;
using testing::RunCli;

class FaultInjectionTest : public ::testing::Test {
 protected:
  fs::path out() const { return dir_ / "out"; }
  std::vector<nlohmann::json> Events() const { return ReadEvents(out() / "events.jsonl"); }
  nlohmann::json Summary() const { return ReadJsonFile(out() / "summary.json"); }

  testing::UniqueTempDir temp_{"faults"};
  fs::path dir_ = temp_.path();
};

std::vector<nlohmann::json> Of(const std::vector<nlohmann::json>& events, const std::string& type,
                               const std::string& what = "") {
  std::vector<nlohmann::json> found;
  for (const auto& e : events) {
    if (e["type"] == type && (what.empty() || e.value("what", "") == what)) found.push_back(e);
  }
  return found;
}

void ExpectTheReserveHeld(const nlohmann::json& summary) {
  EXPECT_EQ(summary["reserve_violations"], 0) << "min soc " << summary["min_battery_soc"];
  EXPECT_GE(summary["min_battery_soc"].get<double>(),
            summary["energy_reserve_fraction"].get<double>());
}

// Both cameras fail for good 30 s in: the aerobot flies on GPS and its other sensors; the
// imaging goal it reaches fails naming the camera, and nothing is reported captured.
TEST_F(FaultInjectionTest, CamerasLostForGoodFailTheImagingGoalsAndNothingIsReportedCaptured) {
  const auto r = RunCli("fly --duration 600 --camera-failure-at 30 --camera-failure 600 --out " +
                        out().string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto events = Events();
  const auto injected = Of(events, "fault", "camera failure");
  ASSERT_EQ(injected.size(), 1u);
  EXPECT_TRUE(injected[0].value("for_good", false)) << injected[0].dump();
  // One fault per camera, not one per frame interval.
  EXPECT_EQ(Of(events, "fault", "navigation capture").size(), 1u);
  EXPECT_EQ(Of(events, "fault", "science capture").size(), 1u);
  EXPECT_TRUE(Of(events, "fault_cleared").empty());
  for (const auto& e : events) {
    if (e["t"].get<double>() > 30.0) {
      EXPECT_NE(e["type"], "capture") << e.dump();
      EXPECT_NE(e["type"], "science_frame") << e.dump();
    }
  }
  bool goal_failed_for_the_camera = false;
  for (const auto& e : Of(events, "observation_state")) {
    if (e["to"] == "failed" && e["reason"].get<std::string>().find("camera") != std::string::npos) {
      goal_failed_for_the_camera = true;
    }
  }
  EXPECT_TRUE(goal_failed_for_the_camera) << "no imaging goal failed for the camera";
  const auto summary = Summary();
  for (const auto& g : summary["goals"]) {
    EXPECT_NE(g["state"], "executed") << g.dump();
    EXPECT_TRUE(g["captured_at"].is_null()) << g.dump();
  }
  EXPECT_EQ(summary["goals_achieved"], 0);
  ExpectTheReserveHeld(summary);
}

// The navigation camera alone fails for a minute: IBME stops, the filter runs on the sensors,
// the science camera still images a ground goal (in five minutes the plan takes ground-goal-2,
// nearer home), and the fault clears when frames come back.
TEST_F(FaultInjectionTest, ANavigationCameraOutageClearsAndTheScienceCameraStillImagesAGoal) {
  const auto r = RunCli(
      "fly --duration 300 --camera-failure-at 20 --camera-failure 60 --camera-failure-camera "
      "navigation --out " +
      out().string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto events = Events();
  const auto injected = Of(events, "fault", "camera failure");
  ASSERT_EQ(injected.size(), 1u);
  EXPECT_EQ(injected[0]["cameras"], nlohmann::json::array({"navigation"}));
  ASSERT_EQ(Of(events, "fault", "navigation capture").size(), 1u);
  EXPECT_TRUE(Of(events, "fault", "science capture").empty());
  const auto cleared = Of(events, "fault_cleared", "navigation capture");
  ASSERT_EQ(cleared.size(), 1u);
  EXPECT_GE(cleared[0]["t"].get<double>(), 80.0);
  EXPECT_LE(cleared[0]["t"].get<double>(), 85.0);
  EXPECT_EQ(cleared[0]["failed_captures"], 20);  // one frame every 3 s for 60 s
  bool captured = false;
  for (const auto& e : Of(events, "capture")) {
    if (e["id"].get<std::string>().rfind("ground-goal-", 0) == 0) {
      captured = true;
      EXPECT_LE(e["miss_distance_m"].get<double>(), e["tolerance_m"].get<double>());
    }
  }
  EXPECT_TRUE(captured);
  ExpectTheReserveHeld(Summary());
}

// A 20 m/s gust (the field aerobot's maximum airspeed is 13 m/s) on top of the 5 m/s westerly,
// for three minutes from 60 s, while the aerobot flies upwind to ground-goal-2: it is blown
// downwind; the planner sees the goal slipping (its ETA revised later, past the mission's end);
// nothing it did not reach is reported executed, and the reserve holds.
TEST_F(FaultInjectionTest,
       AGustAboveTheMaximumAirspeedIsLoggedReplannedAndNothingUnreachedIsAchieved) {
  const auto r =
      RunCli("fly --duration 900 --gust-at 60 --gust 180 --gust-speed 20 --out " + out().string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto events = Events();
  const auto gust = Of(events, "fault", "gust");
  ASSERT_EQ(gust.size(), 1u);
  EXPECT_GT(gust[0]["speed_mps"].get<double>(), gust[0]["max_airspeed_mps"].get<double>());
  EXPECT_DOUBLE_EQ(gust[0]["from_deg"].get<double>(), 265.0);  // the scenario wind's direction
  bool slipped_past_the_end = false;
  for (const auto& e : Of(events, "eta_revised")) {
    const double t = e["t"].get<double>();
    if (t > 60 && t <= 240 && e["new_eta"].get<double>() > 900 &&
        e["new_eta"].get<double>() > e["old_eta"].get<double>()) {
      slipped_past_the_end = true;
    }
  }
  EXPECT_TRUE(slipped_past_the_end) << "the plan never saw a goal slip past the mission's end";
  const auto summary = Summary();
  for (const auto& g : summary["goals"]) {
    if (g["state"] != "executed") {
      EXPECT_TRUE(g["captured_at"].is_null()) << g.dump();
      continue;
    }
    bool captured = false;
    for (const auto& c : Of(events, "capture")) {
      if (c["id"] == g["id"] &&
          c["miss_distance_m"].get<double>() <= c["tolerance_m"].get<double>()) {
        captured = true;
      }
    }
    EXPECT_TRUE(captured) << "executed without a capture within tolerance: " << g.dump();
  }
  ExpectTheReserveHeld(summary);
}

// field-demo cut to ten minutes with its downlink pass in the last three.
constexpr const char* kShortFieldDemo = R"(name: short-field-demo
vehicle: jpl-field-aerobot
seed: 7
duration_s: 600
nav_frame_interval_s: 3.0
origin: {lat_deg: 34.5975, lon_deg: -117.3830, alt_m: 850}
start: {alt_m: 1250, heading_deg: 90, airspeed_mps: 7}
terrain: {source: generated, style: mojave, seed: 11, extent_m: 5000, resolution_m: 2.0,
          base_elevation_m: 850, relief_m: 25}
wind: {mean_speed_mps: 5.0, from_direction_deg: 265, gust_stddev_mps: 1.2, gust_timescale_s: 25}
sensors: {gps_noise_m: 1.5, gps_dropout_rate_per_s: 0}
cameras:
  navigation: {width_px: 320, height_px: 240, hfov_deg: 50, channels: 1, noise_stddev: 2}
  science: {width_px: 1024, height_px: 768, hfov_deg: 75, channels: 3, noise_stddev: 2}
goals:
  - {id: ground-goal-1, lat_deg: 34.5990, lon_deg: -117.3650, priority: 10, tolerance_m: 30, storage_mb: 3}
mission:
  home: {lat_deg: 34.5975, lon_deg: -117.3830}
  home_tolerance_m: 60
  energy_reserve_fraction: 0.15
  airspeed_mps: 10
  planner_interval_s: 10
  science_interval_s: 30
  science_start_s: 60
  signatures: mojave-units
  downlink:
    - {start_s: 420, end_s: 600, rate_kbps: 256}
)";

// The store fills at 200 s: every later frame's products are refused with a fault, the mission
// flies on, the downlink pass still sends what is held, and the store afterwards holds exactly
// what was reported stored, every payload intact.
TEST_F(FaultInjectionTest, AFullStoreRefusesNewProductsKeepsWhatItHoldsAndStillDownlinks) {
  const fs::path scenario = dir_ / "short-field-demo.yaml";
  std::ofstream(scenario) << kShortFieldDemo;
  const auto r = RunCli("fly --scenario " + scenario.string() + " --storage-full-at 200 --out " +
                        out().string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto events = Events();
  const auto full = Of(events, "fault", "storage full");
  ASSERT_EQ(full.size(), 1u);
  const auto held_bytes = full[0]["stored_bytes"].get<std::uint64_t>();
  EXPECT_GT(held_bytes, 0u);
  int stored_products = 0, refused_frames = 0;
  for (const auto& e : Of(events, "science_frame")) {
    const bool before = e["captured_at"].get<double>() < 200.0;
    EXPECT_EQ(e["products"].get<int>() > 0, before) << e.dump();
    stored_products += e["products"].get<int>();
  }
  for (const auto& e : Of(events, "fault", "science products refused")) {
    EXPECT_NE(e["reason"].get<std::string>().find("store full"), std::string::npos) << e.dump();
    ++refused_frames;
  }
  EXPECT_GE(refused_frames, 5);
  ASSERT_EQ(Of(events, "fault", "summary product refused").size(), 1u);
  const auto passes = Of(events, "downlink");
  ASSERT_EQ(passes.size(), 1u);
  EXPECT_GT(passes[0]["products"].get<int>(), 0);
  EXPECT_GT(passes[0]["bytes"].get<double>(), 0);
  EXPECT_TRUE(fs::exists(out() / "downlink" / "pass-1.json"));

  ProductStoreOptions read_only;
  read_only.create_if_missing = false;
  auto store = ProductStore::Open((out() / "store").string(), read_only);
  ASSERT_TRUE(store) << store.error().message;
  EXPECT_EQ(store->StoredBytes().value(), held_bytes) << "nothing added, nothing lost";
  EXPECT_EQ(store->Count().value(), stored_products);
  const auto check = store->Check();
  ASSERT_TRUE(check) << check.error().message;
  EXPECT_TRUE(check->ok());
  ExpectTheReserveHeld(Summary());
}

TEST(FaultInjectionCli, RefusesABadFaultOptionNamingIt) {
  const testing::UniqueTempDir temp("faults_refused");
  const std::string out = temp.File("out");
  // {arguments, the option the error must name}
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--camera-failure-at 10 --camera-failure 5 --camera-failure-camera sonar",
       "--camera-failure-camera"},
      {"--camera-failure-at 10", "--camera-failure-at"},
      {"--gust-at 10 --gust 60 --gust-speed nan", "--gust-speed"},
      {"--gust-at 10 --gust 60 --gust-from 400", "--gust-from"},
      {"--gust-at 10", "--gust-at"},
      {"--storage-full-at -1", "--storage-full-at"},
      {"--storage-full-at 100", "--storage-full-at"},  // after the mission's end
  };
  for (const auto& [args, option] : cases) {
    const auto r = RunCli("fly --duration 60 " + args + " --out " + out);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(option), std::string::npos) << args << "\n" << r.output;
  }
  EXPECT_FALSE(fs::exists(out)) << "nothing flown";
}

}  // namespace
}  // namespace aeroasis
