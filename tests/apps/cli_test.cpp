// The `aeroasis` command as a user runs it: exit codes, messages and the files it writes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "aeroasis/vehicle/replay_vehicle.hpp"
#include "common/run_cli.hpp"
#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"
#include "tiny_scenario.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

using RunResult = testing::CliRun;
using testing::kTinyScenario;
using testing::RunCli;

class CliTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  testing::UniqueTempDir temp_{"cli"};
  fs::path dir_ = temp_.path();
};

TEST_F(CliTest, HelpListsTheSubcommands) {
  const RunResult r = RunCli("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("sim"), std::string::npos);
  EXPECT_NE(r.output.find("inspect"), std::string::npos);
  EXPECT_EQ(RunCli("sim --help").exit_code, 0);
}

TEST_F(CliTest, SimWritesARecordedFlightThatReplaysLikeARealOne) {
  const std::string scenario = Write("tiny.yaml", kTinyScenario);
  const fs::path out = dir_ / "flight";
  const RunResult r = RunCli("sim --scenario " + scenario + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(out.string()), std::string::npos) << "says where its output is";
  auto replay = ReplayVehicle::Open(out.string());
  ASSERT_TRUE(replay) << replay.error().message;
  EXPECT_EQ(replay->frame_count(), 13u);  // t = 0, 5, ..., 60
  EXPECT_NEAR(replay->FrameTime(12), 60.0, 1e-3);
  ASSERT_TRUE(replay->flight().intrinsics);
  EXPECT_EQ(replay->flight().intrinsics->width_px, 160);
  replay->AdvanceTo(30.0);
  auto image = replay->Capture(CameraId::kNavigation);
  ASSERT_TRUE(image) << image.error().message;
  EXPECT_EQ(image->image.width, 160);
  // Truth has one row per frame plus the header; the tailwind image goal was captured.
  std::ifstream truth(out / "truth.csv");
  int lines = 0;
  for (std::string line; std::getline(truth, line);) ++lines;
  EXPECT_EQ(lines, 14);
  EXPECT_TRUE(fs::exists(out / "science" / "goal-a.jpg"));
  std::ifstream summary(out / "sim_summary.json");
  std::stringstream ss;
  ss << summary.rdbuf();
  EXPECT_NE(ss.str().find("\"completed\""), std::string::npos) << ss.str();
}

TEST_F(CliTest, SimRejectsAMalformedScenarioNamingFileAndField) {
  std::string text = kTinyScenario;
  text.replace(text.find("mean_speed_mps: 4"), 17, "mean_speed_mps: -4");
  const std::string scenario = Write("bad.yaml", text);
  const RunResult r = RunCli("sim --scenario " + scenario + " --out " + (dir_ / "o").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("bad.yaml: wind.mean_speed_mps"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "o" / "poses.csv"));
}

TEST_F(CliTest, SimRejectsAnUnknownScenarioName) {
  const RunResult r = RunCli("sim --scenario mars-express --out " + (dir_ / "o").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("mars-express"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("field-demo"), std::string::npos) << r.output;
}

TEST_F(CliTest, InspectRejectsAFolderWithNoImages) {
  fs::create_directories(dir_ / "empty");
  const RunResult r = RunCli("inspect " + (dir_ / "empty").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("no images"), std::string::npos) << r.output;
}

TEST_F(CliTest, InspectRejectsPosesWithAMissingColumnOrANaN) {
  fs::create_directories(dir_ / "f");
  std::ofstream(dir_ / "f" / "a.jpg") << "x";
  std::ofstream(dir_ / "f" / "poses.csv")
      << "filename,lat,alt,timestamp,yaw\na.jpg,34.6,900,2020-01-01T00:00:00Z,\n";
  RunResult r = RunCli("inspect " + (dir_ / "f").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("'lon'"), std::string::npos) << r.output;
  std::ofstream(dir_ / "f" / "poses.csv", std::ios::trunc)
      << "filename,lat,lon,alt,timestamp,yaw\na.jpg,nan,-117.3,900,2020-01-01T00:00:00Z,\n";
  r = RunCli("inspect " + (dir_ / "f").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("'lat'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("nan"), std::string::npos) << r.output;
}

TEST_F(CliTest, InspectSummarisesARealFlight) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  const std::string brighton = std::string(AEROASIS_SHARED_DATA_DIR) + "/aerial/brighton_beach";
  const RunResult r = RunCli("inspect --decode-images " + brighton);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("18 frames"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace aeroasis

namespace aeroasis {
namespace {

TEST_F(CliTest, PlanSolvesAnOptwInstanceAndWritesTheRoute) {
  AEROASIS_REQUIRE_SHARED_DATA("orienteering/optw/c101.txt");
  const fs::path out = dir_ / "plan.json";
  const RunResult r =
      RunCli("plan --optw " + testing::SharedDataPath("orienteering/optw/c101.txt") +
             " --time-limit 0.3 --seed 3 --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(out);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string json = ss.str();
  for (const char* key : {"\"instance\"", "\"score\"", "\"route\"", "\"start_times\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  // c101's reference score is 320; a 0.3 s run must come close.
  const auto pos = json.find("\"score\"");
  const double score = std::stod(json.substr(json.find(':', pos) + 1));
  EXPECT_GE(score, 0.97 * 320);
}

TEST_F(CliTest, PlanRejectsAMalformedInstanceNamingFileAndLine) {
  const std::string bad = Write("bad.txt",
                                "4 10 100 1\n0 200\n  0 40.00 50.00 0.00 0.00 0 0 0 1236\n  1 "
                                "45.00 x 90.00 10.00 1 1 1 912 967\n");
  const RunResult r = RunCli("plan --optw " + bad + " --out " + (dir_ / "p.json").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("bad.txt"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("line"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "p.json"));
}

}  // namespace
}  // namespace aeroasis
