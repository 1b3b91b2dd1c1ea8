// One task of a campaign folder as a Slurm array task runs it (campaign/task.hpp): a task done
// already is not flown again, and a task whose scenario is not the campaign's is refused and
// recorded as failed.
#include "aeroasis/campaign/task.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "campaign/campaign_fixture.hpp"

namespace aeroasis {
namespace {

std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(CampaignPolicy, NamesArePoliciesAndAnythingElseIsRefused) {
  EXPECT_EQ(campaign::PolicyNamed("oracle").value(), PlanningPolicy::kOracle);
  EXPECT_EQ(campaign::PolicyNamed("static").value(), PlanningPolicy::kStatic);
  auto bad = campaign::PolicyNamed("greedy");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "policy: expected continuous, static or oracle, got 'greedy'");
}

using CampaignTaskOfFolder = testing::CampaignFolderTest;

TEST_F(CampaignTaskOfFolder, ATaskDoneAlreadyIsNotFlownAgainAndAnIndexPastTheEndIsRefused) {
  ASSERT_TRUE(campaign::CampaignFolder::Open(dir_, spec_));
  const campaign::CampaignTask task = campaign::TaskAt(spec_, 4).value();
  WriteSummary(task, 7.5, 2);
  const std::string before = ReadText(campaign::SummaryPath(dir_, task));
  EXPECT_EQ(campaign::RunTaskOfFolder(dir_, 4), RunOutcome::kSucceeded);
  EXPECT_EQ(ReadText(campaign::SummaryPath(dir_, task)), before);
  EXPECT_EQ(campaign::RunTaskOfFolder(dir_, 9), RunOutcome::kRefusedInput);
  EXPECT_EQ(campaign::RunTaskOfFolder(dir_ / "no-such-campaign", 0), RunOutcome::kRefusedInput);
}

TEST_F(CampaignTaskOfFolder, AScenarioThatIsNotTheCampaignsIsRefusedAndRecordedAsFailed) {
  spec_.scenario_name = "another-mission";  // the folder says so; field-demo's name differs
  ASSERT_TRUE(campaign::CampaignFolder::Open(dir_, spec_));
  EXPECT_EQ(campaign::RunTaskOfFolder(dir_, 1), RunOutcome::kRefusedInput);
  const campaign::CampaignTask task = campaign::TaskAt(spec_, 1).value();
  EXPECT_FALSE(std::filesystem::exists(campaign::SummaryPath(dir_, task)));
  const std::string failed = ReadText(campaign::FailurePath(dir_, task));
  EXPECT_NE(failed.find("name: expected another-mission (the campaign's scenario), got field-demo"),
            std::string::npos)
      << failed;
}

}  // namespace
}  // namespace aeroasis
