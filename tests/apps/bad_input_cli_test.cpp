// "no input aborts the process": every case found becomes a run of the `aeroasis`
// command, asserted on its exit code, its message and what it wrote.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/core/utf8.hpp"
#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"
#include "tiny_scenario.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

using testing::kTinyScenario;
using testing::RunCli;

constexpr int kBadInput = 2;

class BadInputCliTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name, std::ios::binary) << text;
    return (dir_ / name).string();
  }
  static std::string Replaced(std::string text, const std::string& from, const std::string& to) {
    text.replace(text.find(from), from.size(), to);
    return text;
  }
  // Every text file the run wrote under `root` is valid UTF-8.
  static void ExpectAllTextIsUtf8(const fs::path& root) {
    int files = 0;
    for (const auto& entry : fs::recursive_directory_iterator(root)) {
      const std::string ext = entry.path().extension().string();
      if (!entry.is_regular_file() ||
          (ext != ".json" && ext != ".jsonl" && ext != ".csv" && ext != ".html")) {
        continue;
      }
      std::ifstream in(entry.path(), std::ios::binary);
      std::stringstream text;
      text << in.rdbuf();
      EXPECT_FALSE(FirstInvalidUtf8(text.str())) << EscapeInvalidUtf8(entry.path().string());
      ++files;
    }
    EXPECT_GT(files, 0) << "no text outputs under " << EscapeInvalidUtf8(root.string());
  }
  testing::UniqueTempDir temp_{"bad_input"};
  fs::path dir_ = temp_.path();
};

// --- numbers on the command line --------------------------------------------------------------

TEST_F(BadInputCliTest, ANonFiniteOrHugeDurationIsRefusedNamingTheOptionAndRange) {
  for (const char* value : {"nan", "inf", "1e20", "0", "-5"}) {
    for (const char* command : {"fly", "sim"}) {
      const auto r =
          RunCli(std::string(command) + " --duration " + value + " --out " + (dir_ / "o").string());
      EXPECT_EQ(r.exit_code, kBadInput) << command << " " << value << ": " << r.output;
      EXPECT_NE(r.output.find("--duration: expected a number in [1, 1e+07] s, got '" +
                              std::string(value) + "'"),
                std::string::npos)
          << r.output;
    }
  }
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

TEST_F(BadInputCliTest, ANegativeSeedIsRefusedNotWrappedTo2To64) {
  for (const char* command : {"fly --seed -1", "sim --seed -1", "plan --optw x.txt --seed -1"}) {
    const auto r = RunCli(std::string(command) + " --out " + (dir_ / "o").string());
    EXPECT_EQ(r.exit_code, kBadInput) << command << ": " << r.output;
    EXPECT_NE(r.output.find("--seed: expected a seed, a whole number in [0, "
                            "18446744073709551615], got '-1'"),
              std::string::npos)
        << r.output;
  }
}

TEST_F(BadInputCliTest, CountsBudgetsAndFaultsOutOfRangeAreRefused) {
  const std::string out = " --out " + (dir_ / "o").string();
  struct Case {
    std::string args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"campaign --runs 0", "--runs: expected a whole number in [1, 100000], got '0'"},
      {"campaign --runs 2.5", "--runs: expected a whole number in [1, 100000], got '2.5'"},
      {"campaign --jobs -1", "--jobs: expected a whole number in [0, 1024], got '-1'"},
      {"plan --optw x.txt --time-limit nan", "--time-limit: expected a number in [0.001, 1e+06] s"},
      {"plan --optw x.txt --time-limit 0", "--time-limit: expected a number in [0.001, 1e+06] s"},
      {"plan --optw x.txt --max-iterations 1e9",
       "--max-iterations: expected a whole number in [0, 2147483647], got '1e9'"},
      {"fly --battery-loss 1.5", "--battery-loss: expected a number in [0, 1], got '1.5'"},
      {"fly --battery-loss nan", "--battery-loss: expected a number in [0, 1], got 'nan'"},
      {"fly --gps-outage -5", "--gps-outage: expected a number in [0, 1e+07] s, got '-5'"},
      {"fly --gps-outage-at 100", "--gps-outage-at requires --gps-outage"},
      {"fly --gps-outage-at 99999 --gps-outage 10",
       "--gps-outage-at: 99999 s is after the end of the mission"},
      {"replay x --fx-px -3", "--fx-px: expected a number in [1, 1e+06] px, got '-3'"},
      {"replay x --max-frames 0", "--max-frames: expected a whole number in [1, 2147483647]"},
  };
  for (const Case& c : cases) {
    const auto r = RunCli(c.args + out);
    EXPECT_EQ(r.exit_code, kBadInput) << c.args << ": " << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << ": " << r.output;
    // A range is printed as a person writes it, never as the 309 digits of the largest double.
    EXPECT_EQ(r.output.find("17976931348623157"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

// --- text that is not UTF-8 -------------------------------------------------------------------

TEST_F(BadInputCliTest, AScenarioNameOrGoalIdThatIsNotUtf8IsRefusedAtLoad) {
  const std::string name =
      Write("name.yaml", Replaced(kTinyScenario, "name: tiny", "name: t\xFFny"));
  auto r = RunCli("sim --scenario " + name + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, kBadInput) << r.output;
  EXPECT_NE(r.output.find("name.yaml: line 1: name: expected UTF-8 text, got byte 0xFF"),
            std::string::npos)
      << EscapeInvalidUtf8(r.output);
  const std::string goal =
      Write("goal.yaml", Replaced(kTinyScenario, "id: goal-a", "id: goal-\xC3"));
  r = RunCli("fly --scenario " + goal + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, kBadInput) << EscapeInvalidUtf8(r.output);
  EXPECT_NE(r.output.find("goal.yaml: line 14: route[0].id: expected UTF-8 text, got byte 0xC3"),
            std::string::npos)
      << EscapeInvalidUtf8(r.output);
  EXPECT_FALSE(fs::exists(dir_ / "o"));
  EXPECT_FALSE(FirstInvalidUtf8(r.output)) << "the log itself stays UTF-8";
}

TEST_F(BadInputCliTest, AFlightFolderNamedInBadBytesIsSimulatedReplayedAndInspected) {
  const std::string scenario = Write("tiny.yaml", kTinyScenario);
  const fs::path flight = dir_ / "flight-\xFF\xFE";
  auto r = RunCli("sim --scenario " + scenario + " --out '" + flight.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << EscapeInvalidUtf8(r.output);
  // A frame whose file name is not UTF-8 either.
  fs::rename(flight / "NAV_00001.jpg", flight / "NAV_\xE9.jpg");
  {
    std::ifstream in(flight / "poses.csv");
    std::stringstream text;
    text << in.rdbuf();
    std::ofstream(flight / "poses.csv", std::ios::trunc)
        << Replaced(text.str(), "NAV_00001.jpg", "NAV_\xE9.jpg");
  }
  const fs::path out = dir_ / "replay-\xFF";
  r = RunCli("replay '" + flight.string() + "' --quiet --out '" + out.string() + "'");
  EXPECT_EQ(r.exit_code, 0) << EscapeInvalidUtf8(r.output);
  EXPECT_FALSE(FirstInvalidUtf8(r.output)) << "the log stays UTF-8";
  EXPECT_TRUE(fs::exists(out / "summary.json"));
  ExpectAllTextIsUtf8(out);
  r = RunCli("inspect --json '" + flight.string() + "'");
  EXPECT_EQ(r.exit_code, 0) << EscapeInvalidUtf8(r.output);
  EXPECT_FALSE(FirstInvalidUtf8(r.output)) << EscapeInvalidUtf8(r.output);
  EXPECT_NE(r.output.find("flight-\\\\xFF\\\\xFE"), std::string::npos) << r.output;  // \ in JSON
}

// --- a damaged JPEG is bad data, not a frame -----------------------------------------------------

TEST_F(BadInputCliTest, AJpegCutShortIsNamedByInspectAndSkippedByReplay) {
  const std::string scenario = Write("tiny.yaml", kTinyScenario);
  const fs::path flight = dir_ / "flight";
  ASSERT_EQ(RunCli("sim --scenario " + scenario + " --out " + flight.string()).exit_code, 0);
  // Cut in the middle of the image data with the end-of-image marker put back: libjpeg decodes
  // it with only a warning, the lower rows grey.
  const fs::path frame = flight / "NAV_00002.jpg";
  std::string bytes;
  {
    std::ifstream in(frame, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    bytes = ss.str();
  }
  bytes.resize(bytes.size() * 3 / 5);
  while (!bytes.empty() && static_cast<unsigned char>(bytes.back()) == 0xFF) bytes.pop_back();
  std::ofstream(frame, std::ios::binary | std::ios::trunc) << bytes << "\xFF\xD9";
  auto r = RunCli("inspect --decode-images " + flight.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("bad image: " + frame.string() + ": corrupt JPEG"), std::string::npos)
      << r.output;
  r = RunCli("replay " + flight.string() + " --quiet --out " + (dir_ / "replay").string());
  EXPECT_NE(r.output.find("skipped " + frame.string() + ": corrupt JPEG"), std::string::npos)
      << r.output;
}

// --- an error logged is a non-zero exit ---------------------------------------------------------

TEST_F(BadInputCliTest, ReplayFailsWhenTheMosaicIsEmptyAndStillWritesTheRest) {
  const std::string scenario = Write("tiny.yaml", kTinyScenario);
  const fs::path flight = dir_ / "flight";
  ASSERT_EQ(RunCli("sim --scenario " + scenario + " --out " + flight.string()).exit_code, 0);
  // Every frame pitched 80 degrees up: the camera sees the horizon, no frame lands on the ground.
  std::ifstream in(flight / "poses.csv");
  std::string header;
  std::getline(in, header);
  std::string rows = header + "\n";
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    cells[7] = "80";  // pitch_deg
    for (std::size_t i = 0; i < cells.size(); ++i) rows += (i ? "," : "") + cells[i];
    rows += "\n";
  }
  in.close();
  ASSERT_NE(header.find(",height_agl_m,pitch_deg,"), std::string::npos) << header;
  std::ofstream(flight / "poses.csv", std::ios::trunc) << rows;
  const fs::path out = dir_ / "replay";
  const auto r = RunCli("replay " + flight.string() + " --quiet --out " + out.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("the mosaic is empty"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(out / "summary.json"));
  EXPECT_TRUE(fs::exists(out / "trajectory.csv"));
}

// --- YAML that yaml-cpp takes silently or aborts on ------------------------------------------

TEST_F(BadInputCliTest, AKeyThatIsAListOrARepeatedKeyIsAnErrorNotAnAbort) {
  const std::string list_key = Write("list_key.yaml", std::string(kTinyScenario) + "[a, b]: 1\n");
  auto r = RunCli("sim --scenario " + list_key + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, kBadInput) << r.output;
  EXPECT_NE(r.output.find("list_key.yaml: line 15: top level: expected a field name as the key"),
            std::string::npos)
      << r.output;
  const std::string repeated = Write("repeated.yaml", std::string(kTinyScenario) + "seed: 9\n");
  r = RunCli("fly --scenario " + repeated + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, kBadInput) << r.output;
  EXPECT_NE(r.output.find("repeated.yaml: line 15: seed: repeated (first at line 3)"),
            std::string::npos)
      << r.output;
  const std::string deep =
      Write("deep.yaml", std::string(kTinyScenario) + "x: " + std::string(800, '[') + "\n");
  r = RunCli("sim --scenario " + deep + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, kBadInput) << r.output;
  EXPECT_NE(r.output.find("nested too deeply"), std::string::npos) << r.output;
  r = RunCli("sim --scenario " + dir_.string() + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, kBadInput) << r.output;
  EXPECT_NE(r.output.find(dir_.string() + ": is a folder, expected a file"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

// --- orienteering instances --------------------------------------------------------------------

TEST_F(BadInputCliTest, AnInstanceOf100000PointsIsRefusedNamingTheFieldNotAnAbort) {
  std::string optw = "1 100000 100000 100\n0 200\n";
  std::string op = "1000 1\n";
  for (int i = 0; i <= 100000; ++i) {
    // i x y d S f a <a entries> O C, as the Solomon files have them.
    optw += std::to_string(i) + " " + std::to_string(i % 997) + " " + std::to_string(i % 991) +
            " 1 1 0 1 1 0 5000\n";
    op += std::to_string(i % 997) + " " + std::to_string(i % 991) + " 1\n";
  }
  op += "0 0 0\n";
  auto r =
      RunCli("plan --optw " + Write("big_optw.txt", optw) + " --out " + (dir_ / "p.json").string());
  EXPECT_EQ(r.exit_code, kBadInput) << r.output;
  EXPECT_NE(r.output.find("big_optw.txt:1: field 3 (N): expected at most 5000 customers"),
            std::string::npos)
      << r.output;
  r = RunCli("plan --optw " + Write("big_op.txt", op) + " --out " + (dir_ / "p.json").string());
  EXPECT_EQ(r.exit_code, kBadInput) << r.output;
  EXPECT_NE(r.output.find("big_op.txt:5004: 100002 points after the header"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "p.json"));
}

// --- an exception is a message and exit code 3, not an abort
// --------------------------------------

TEST_F(BadInputCliTest, RunningOutOfMemoryIsReportedWithTheCommandsName) {
  // 5,000 goals (the limit) need a 200 MB travel matrix; 500 MB of address space holds the
  // program and its libraries but not that as well, so the allocation fails.
  std::string optw = "1 5000 5000 100\n0 200\n0 50 50 0 0 0 0 0 100000\n";
  for (int i = 1; i <= 5000; ++i) {
    optw += std::to_string(i) + " " + std::to_string(i % 997) + " " + std::to_string(i % 991) +
            " 1 1 0 1 1 0 100000\n";
  }
  const std::string path = Write("optw5000.txt", optw);
  const auto r =
      testing::RunShell("ulimit -v 500000; " + std::string(AEROASIS_CLI_PATH) + " plan --optw " +
                        path + " --out " + (dir_ / "p.json").string() + " 2>&1");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("plan: unexpected error, the run was stopped: std::bad_alloc"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "p.json"));
}

}  // namespace
}  // namespace aeroasis
