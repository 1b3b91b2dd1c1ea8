// The campaign's task list and per-run layout: which tasks are done, missing or failed.
#include "aeroasis/campaign/layout.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "aeroasis/campaign/results.hpp"
#include "campaign/campaign_fixture.hpp"

namespace aeroasis::campaign {
namespace {

namespace fs = std::filesystem;
using LayoutTest = testing::CampaignFolderTest;

TEST_F(LayoutTest, TasksAreSeedMajorOverTheThreePolicies) {
  const std::vector<CampaignTask> tasks = Tasks(spec_);
  ASSERT_EQ(tasks.size(), 9u);
  EXPECT_EQ(tasks[0].Id(), "5-continuous");
  EXPECT_EQ(tasks[4].Id(), "6-static");
  EXPECT_EQ(tasks[8].Id(), "7-oracle");
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    EXPECT_EQ(tasks[i].index, i);
    auto at = TaskAt(spec_, i);
    ASSERT_TRUE(at);
    EXPECT_EQ(at->Id(), tasks[i].Id());
  }
  auto past = TaskAt(spec_, 9);
  ASSERT_FALSE(past);
  EXPECT_NE(past.error().message.find("[0, 8]"), std::string::npos) << past.error().message;
  EXPECT_EQ(RunDir("/c", tasks[4]), fs::path("/c/runs/6-static"));
}

TEST_F(LayoutTest, OnlyTasksWithTheirSummaryAreDone) {
  const std::vector<CampaignTask> tasks = Tasks(spec_);
  WriteSummary(tasks[0], 10, 1);
  WriteSummary(tasks[5], 12, 2);
  const std::vector<TaskStatus> scan = ScanTasks(dir_, spec_);
  ASSERT_EQ(scan.size(), tasks.size());
  for (const TaskStatus& s : scan) {
    const bool written = s.task.index == 0 || s.task.index == 5;
    EXPECT_EQ(s.state, written ? TaskState::kDone : TaskState::kMissing) << s.task.Id();
  }
  ASSERT_TRUE(scan[5].summary);
  EXPECT_EQ(scan[5].summary->science_value, 12);
  EXPECT_EQ(scan[5].summary->goals_achieved, 2);
}

TEST_F(LayoutTest, ASummaryThatIsNotTheTasksIsNotDone) {
  const std::vector<CampaignTask> tasks = Tasks(spec_);
  CampaignTask other_seed = tasks[1];
  other_seed.seed = 99;
  WriteSummary(other_seed, 10, 1);
  fs::create_directories(RunDir(dir_, tasks[1]));
  fs::rename(SummaryPath(dir_, other_seed), SummaryPath(dir_, tasks[1]));
  fs::create_directories(RunDir(dir_, tasks[2]));
  std::ofstream(SummaryPath(dir_, tasks[2])) << "{\"scenario\": ";  // torn
  const std::vector<TaskStatus> scan = ScanTasks(dir_, spec_);
  EXPECT_EQ(scan[1].state, TaskState::kFailed);
  EXPECT_NE(scan[1].reason.find("seed: expected 5, got 99"), std::string::npos) << scan[1].reason;
  EXPECT_NE(scan[1].reason.find("5-static/summary.json"), std::string::npos) << scan[1].reason;
  EXPECT_EQ(scan[2].state, TaskState::kFailed);
  EXPECT_NE(scan[2].reason.find("not valid JSON"), std::string::npos) << scan[2].reason;
}

TEST_F(LayoutTest, AFailedTaskIsReportedBySeedAndPolicyWithItsReason) {
  const CampaignTask task = Tasks(spec_)[4];
  ASSERT_TRUE(WriteTaskFailure(dir_, task, "mission.signatures: not a readable file"));
  const std::vector<TaskStatus> scan = ScanTasks(dir_, spec_);
  EXPECT_EQ(scan[4].state, TaskState::kFailed);
  EXPECT_EQ(DescribeNotDone(scan[4]),
            "seed 6 static: failed: mission.signatures: not a readable file");
  EXPECT_EQ(DescribeNotDone(scan[3]), "seed 6 continuous: not run");
  // A later success wins over an earlier failure's marker.
  WriteSummary(task, 3, 1);
  EXPECT_EQ(ScanTasks(dir_, spec_)[4].state, TaskState::kDone);
}

TEST_F(LayoutTest, TheFolderKeepsItsSpecAndAcceptsMoreRunsOfTheSameCampaign) {
  {
    auto folder = CampaignFolder::Open(dir_ / "c", spec_);
    ASSERT_TRUE(folder) << folder.error().message;
  }
  auto spec = ReadSpec(dir_ / "c");
  ASSERT_TRUE(spec) << spec.error().message;
  EXPECT_EQ(spec->scenario, "field-demo");
  EXPECT_EQ(spec->first_seed, 5u);
  EXPECT_EQ(spec->runs, 3);
  CampaignSpec more = spec_;
  more.runs = 5;
  auto again = CampaignFolder::Open(dir_ / "c", more);
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_EQ(ReadSpec(dir_ / "c")->runs, 5);
}

TEST_F(LayoutTest, TheFolderRefusesAnotherCampaignOtherFilesAndASecondHolder) {
  auto folder = CampaignFolder::Open(dir_ / "c", spec_);
  ASSERT_TRUE(folder) << folder.error().message;
  auto second = CampaignFolder::Open(dir_ / "c", spec_);
  ASSERT_FALSE(second);
  EXPECT_NE(second.error().message.find("in use"), std::string::npos) << second.error().message;
  auto collect = CampaignFolder::OpenExisting(dir_ / "c");
  EXPECT_FALSE(collect);
  folder = Fail("let go");  // the lock goes with the holder

  CampaignSpec other = spec_;
  other.first_seed = 6;
  auto mismatch = CampaignFolder::Open(dir_ / "c", other);
  ASSERT_FALSE(mismatch);
  EXPECT_NE(mismatch.error().message.find("another campaign"), std::string::npos)
      << mismatch.error().message;

  fs::create_directories(dir_ / "photos");
  std::ofstream(dir_ / "photos" / "holiday.jpg") << "x";
  auto not_campaign = CampaignFolder::Open(dir_ / "photos", spec_);
  ASSERT_FALSE(not_campaign);
  EXPECT_NE(not_campaign.error().message.find("holiday.jpg"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir_ / "photos" / "holiday.jpg"));
  EXPECT_FALSE(fs::exists(SpecPath(dir_ / "photos")));
}

TEST_F(LayoutTest, ASpecWithABadFieldIsRefusedNamingTheFileAndField) {
  std::ofstream(SpecPath(dir_)) << R"({"scenario": "x", "scenario_name": "x", "first_seed": -1,
                                       "runs": 2})";
  auto spec = ReadSpec(dir_);
  ASSERT_FALSE(spec);
  EXPECT_NE(spec.error().message.find("campaign_spec.json: first_seed"), std::string::npos)
      << spec.error().message;
}

}  // namespace
}  // namespace aeroasis::campaign
