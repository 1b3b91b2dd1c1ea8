// `aeroasis replay` runs the onboard science on the recorded frames: a product store that
// `aeroasis downlink` reads, targets.geojson, and a science entry in summary.json.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "common/run_cli.hpp"
#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"
#include "tiny_scenario.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::RunCli;

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// Real colour frames (the first five of Brighton Beach, intrinsics from EXIF, no flags).
TEST(ReplayScience, RealFramesGoThroughOnboardScienceIntoAStoreTheDownlinkReads) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  const testing::UniqueTempDir tmp("replay_science");
  const fs::path out = tmp / "replay";
  auto r = RunCli("replay " + testing::SharedDataPath("aerial/brighton_beach") +
                  " --quiet --max-frames 5 --science-interval 0 --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json summary = ReadJson(out / "summary.json");
  ASSERT_TRUE(summary.contains("science")) << summary.dump(2);
  const nlohmann::json& science = summary["science"];
  EXPECT_EQ(science["signatures"], "mojave-units");
  EXPECT_EQ(science["frames_analysed"], 5);  // every frame, at interval 0
  EXPECT_GE(science["products_stored"].get<int>(), 5);
  EXPECT_TRUE(science["faults"].empty()) << science["faults"].dump();
  const nlohmann::json targets = ReadJson(out / "targets.geojson");
  EXPECT_EQ(targets["type"], "FeatureCollection");
  EXPECT_EQ(targets["features"].size(), science["targets"].get<std::size_t>());
  for (const auto& f : targets["features"]) {
    EXPECT_EQ(f["geometry"]["type"], "Point");
    EXPECT_FALSE(f["properties"]["signature"].get<std::string>().empty());
  }

  // The store is the one `fly` writes: a downlink pass over it selects within its budget.
  const fs::path manifest = tmp / "pass.json";
  r = RunCli("downlink --store " + (out / "store").string() + " --budget 200000 --out " +
             manifest.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json pass = ReadJson(manifest);
  EXPECT_GE(pass["selected"].size(), 1u) << pass.dump(2);
  EXPECT_LE(pass["total_bytes"].get<double>(), 200000);
}

// A simulated flight's grey navigation frames: the colour signatures cannot read them, and every
// frame says so (the replay goes on); the cadence picks frames; a bad set is refused by name.
TEST(ReplayScience, GreyFramesAreFaultsNamingWhyTheCadencePicksFramesABadSetIsRefused) {
  const testing::UniqueTempDir tmp("replay_science_grey");
  std::ofstream(tmp / "tiny.yaml") << testing::kTinyScenario;
  const fs::path flight = tmp / "flight";
  auto r = RunCli("sim --scenario " + (tmp / "tiny.yaml").string() + " --out " + flight.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCli("replay " + flight.string() + " --quiet --science-interval 20 --out " +
             (tmp / "replay").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json science = ReadJson(tmp / "replay" / "summary.json")["science"];
  EXPECT_EQ(science["frames_analysed"], 4);  // t = 0, 20, 40, 60 of frames every 5 s
  EXPECT_EQ(science["products_stored"], 0);
  ASSERT_EQ(science["faults"].size(), 4u);
  EXPECT_NE(science["faults"][0].get<std::string>().find("1 channels"), std::string::npos)
      << science["faults"][0];
  r = RunCli("replay " + flight.string() + " --quiet --signatures no-such-set --out " +
             (tmp / "bad").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("no-such-set"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace aeroasis
