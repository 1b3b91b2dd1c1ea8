// `aeroasis campaign` with the local engine as a user runs it: one folder per task, re-runs that
// run only what is missing, failed tasks named by seed and policy, and `campaign collect`.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"
#include "tiny_scenario.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::RunCli;

// The tiny scenario with a ground goal: a one-minute mission, well under a second of CPU.
const std::string kScenario = std::string(testing::kTinyScenario) + R"(goals:
  - {id: goal-a, lat_deg: 34.6005, lon_deg: -117.3750, priority: 10, tolerance_m: 30}
mission:
  return_home: false
)";

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class CampaignCli : public ::testing::Test {
 protected:
  void SetUp() override {
    scenario_ = (dir_ / "tiny.yaml").string();
    std::ofstream(scenario_) << kScenario;
  }
  testing::CliRun Campaign(const std::string& scenario, const fs::path& out,
                           const std::string& more = "") {
    return RunCli("campaign --scenario " + scenario + " --runs 2 --jobs 2 --out " + out.string() +
                  " " + more);
  }
  testing::UniqueTempDir temp_{"campaign_cli"};
  fs::path dir_ = temp_.path();
  std::string scenario_;
};

TEST_F(CampaignCli, EachTaskHasItsFolderAndARerunRunsOnlyTheMissingOnes) {
  const fs::path out = dir_ / "c";
  const auto first = Campaign(scenario_, out);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  for (const char* run :
       {"5-continuous", "5-static", "5-oracle", "6-continuous", "6-static", "6-oracle"}) {
    const auto summary = nlohmann::json::parse(ReadText(out / "runs" / run / "summary.json"));
    EXPECT_EQ(summary["scenario"], "tiny") << run;
    EXPECT_TRUE(summary.contains("wall_breakdown_s")) << "the summary fly writes";
    EXPECT_TRUE(fs::exists(out / "runs" / run / "timing.json"));
  }
  const std::string json = ReadText(out / "campaign.json");
  const auto j = nlohmann::json::parse(json);
  EXPECT_EQ(j["runs"], 2);
  EXPECT_TRUE(j["policies"].contains("static"));
  EXPECT_TRUE(j["ratios"]["continuous/oracle"].contains("ci_low"));
  EXPECT_TRUE(fs::exists(out / "campaign.html"));
  EXPECT_GT(nlohmann::json::parse(ReadText(out / "campaign_timing.json"))["missions_per_core_hour"]
                .get<double>(),
            0);
  EXPECT_NE(first.output.find("tasks done"), std::string::npos) << "progress lines";

  fs::remove_all(out / "runs" / "6-static");
  fs::remove(out / "campaign.json");
  const auto again = Campaign(scenario_, out);
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_NE(again.output.find("5 done already, 1 to run"), std::string::npos) << again.output;
  EXPECT_EQ(ReadText(out / "campaign.json"), json) << "the same seeds, the same bytes";

  const auto nothing = Campaign(scenario_, out);
  ASSERT_EQ(nothing.exit_code, 0) << nothing.output;
  EXPECT_NE(nothing.output.find("6 done already, 0 to run"), std::string::npos);
}

TEST_F(CampaignCli, AFailedTaskIsReportedBySeedAndPolicyAndTheExitSaysSo) {
  std::string text = kScenario;
  text += "  signatures: " + (dir_ / "no-such-signatures.yaml").string() + "\n";
  const std::string broken = (dir_ / "broken.yaml").string();
  std::ofstream(broken) << text;
  const fs::path out = dir_ / "c";
  const auto r = Campaign(broken, out);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  for (const char* task : {"seed 5 continuous: failed", "seed 6 oracle: failed"}) {
    EXPECT_NE(r.output.find(task), std::string::npos) << task << "\n" << r.output;
  }
  EXPECT_NE(ReadText(out / "runs" / "6-static" / "failed.txt").find("no-such-signatures.yaml"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(out / "campaign.json"));
  EXPECT_NE(r.output.find("6 of 6 tasks not done"), std::string::npos) << r.output;
}

TEST_F(CampaignCli, CollectNamesTheTasksNotRunAndMergesWhenAllAreDone) {
  const fs::path out = dir_ / "c";
  ASSERT_EQ(Campaign(scenario_, out).exit_code, 0);
  const std::string json = ReadText(out / "campaign.json");
  fs::remove(out / "campaign.json");
  const auto collected = RunCli("campaign collect " + out.string());
  ASSERT_EQ(collected.exit_code, 0) << collected.output;
  EXPECT_EQ(ReadText(out / "campaign.json"), json);
  fs::remove_all(out / "runs" / "5-oracle");
  const auto partial = RunCli("campaign collect " + out.string());
  EXPECT_EQ(partial.exit_code, 1) << partial.output;
  EXPECT_NE(partial.output.find("seed 5 oracle: not run"), std::string::npos) << partial.output;
  const auto not_campaign = RunCli("campaign collect " + dir_.string());
  EXPECT_EQ(not_campaign.exit_code, 2) << not_campaign.output;
  EXPECT_NE(not_campaign.output.find("campaign_spec.json"), std::string::npos);
}

TEST_F(CampaignCli, AFolderOfAnotherCampaignOrOfOtherThingsIsRefused) {
  const fs::path out = dir_ / "c";
  fs::create_directories(out);
  std::ofstream(out / "notes.txt") << "mine";
  const auto other = Campaign(scenario_, out);
  EXPECT_EQ(other.exit_code, 2) << other.output;
  EXPECT_NE(other.output.find("notes.txt"), std::string::npos) << other.output;
  EXPECT_EQ(ReadText(out / "notes.txt"), "mine");
  const auto bad_engine =
      RunCli("campaign --engine local --partition x --out " + (dir_ / "d").string());
  EXPECT_EQ(bad_engine.exit_code, 2) << bad_engine.output;
  EXPECT_NE(bad_engine.output.find("for --engine slurm"), std::string::npos);
}

TEST_F(CampaignCli, TheSlurmEngineWithoutSlurmSaysSo) {
  const auto r = testing::RunShell("PATH=/nonexistent " + std::string(AEROASIS_CLI_PATH) +
                                   " campaign --engine slurm --runs 1 --scenario " + scenario_ +
                                   " --out " + (dir_ / "c").string() + " 2>&1");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("sbatch: cannot run it"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace aeroasis
