// The Slurm engine's text: the sbatch script of the job array, and reading sbatch and squeue.
#include "aeroasis/campaign/slurm.hpp"

#include <gtest/gtest.h>

namespace aeroasis::campaign {
namespace {

TEST(SlurmArray, ConsecutiveIndicesBecomeRanges) {
  EXPECT_EQ(ArrayIndexList({0, 1, 2, 3, 7, 9, 10, 11}), "0-3,7,9-11");
  EXPECT_EQ(ArrayIndexList({11, 4, 4, 5}), "4-5,11");
  EXPECT_EQ(ArrayIndexList({8}), "8");
}

TEST(SlurmScript, SubmitsOneArrayWithTheOptionsAndRunsOneTaskPerArrayTask) {
  SlurmOptions o;
  o.partition = "gpu-short";
  o.account = "mars2026";
  o.time_limit = "0:30:00";
  o.cpus_per_task = 2;
  o.mem_mb = 4096;
  o.max_parallel = 10;
  o.extra_args = {"--qos=long"};
  ASSERT_TRUE(o.Validate());
  const std::string s =
      SbatchScript(o, "aeroasis-field-demo", "/opt/aero sis/aeroasis", "/shared/it's/c", {4, 7, 8});
  EXPECT_EQ(s.rfind("#!/bin/sh\n", 0), 0u);
  for (const char* line :
       {"#SBATCH --array=4,7-8%10\n", "#SBATCH --partition=gpu-short\n",
        "#SBATCH --account=mars2026\n", "#SBATCH --time=0:30:00\n", "#SBATCH --cpus-per-task=2\n",
        "#SBATCH --mem=4096M\n", "#SBATCH --qos=long\n", "#SBATCH --job-name=aeroasis-field-demo\n",
        "#SBATCH --output=/shared/it's/c/slurm/logs/task-%a.log\n",
        "exec '/opt/aero sis/aeroasis' campaign run-task '/shared/it'\\''s/c' "
        "\"$SLURM_ARRAY_TASK_ID\"\n"}) {
    EXPECT_NE(s.find(line), std::string::npos) << line << "\n---\n" << s;
  }
  EXPECT_EQ(s.find("#SBATCH --array", s.find("#SBATCH --array") + 1), std::string::npos)
      << "one job array";
}

TEST(SlurmScript, DefaultsLeaveThePartitionAccountAndTimeToTheCluster) {
  const std::string s = SbatchScript({}, "j", "/a", "/d", {0, 1, 2});
  EXPECT_EQ(s.find("--partition"), std::string::npos);
  EXPECT_EQ(s.find("--account"), std::string::npos);
  EXPECT_EQ(s.find("--time"), std::string::npos);
  EXPECT_NE(s.find("#SBATCH --array=0-2\n"), std::string::npos);
}

TEST(SlurmOptions, BadValuesAreRefusedNamingTheOption) {
  const auto refused = [](SlurmOptions o, const std::string& option) {
    auto s = o.Validate();
    ASSERT_FALSE(s) << option;
    EXPECT_EQ(s.error().message.rfind(option, 0), 0u) << s.error().message;
  };
  SlurmOptions o;
  o.time_limit = "30 minutes";
  refused(o, "slurm.time_limit");
  for (const char* ok : {"30", "30:00", "1:00:00", "2-0", "2-12:00", "1-0:0:10"}) {
    o.time_limit = ok;
    EXPECT_TRUE(o.Validate()) << ok;
  }
  o = {};
  o.partition = "a\n#SBATCH --uid=0";
  refused(o, "slurm.partition");
  o = {};
  o.account = "a b";
  refused(o, "slurm.account");
  o = {};
  o.extra_args = {"qos=long"};
  refused(o, "slurm.extra_args");
  o = {};
  o.poll_interval_s = 0.5;
  refused(o, "slurm.poll_interval_s");
}

TEST(SlurmOutput, TheJobIdIsReadFromSbatchParsable) {
  EXPECT_EQ(*ParseSbatchJobId("1234\n"), "1234");
  EXPECT_EQ(*ParseSbatchJobId("77;cluster-a\n"), "77");
  EXPECT_FALSE(ParseSbatchJobId("sbatch: error: invalid partition specified: x\n"));
  EXPECT_FALSE(ParseSbatchJobId(""));
}

TEST(SlurmOutput, SqueueStatesAreCountedAsQueuedOrRunningAndEndedOnesNot) {
  const QueueCounts c = ParseSqueueStates(
      "PENDING\nRUNNING\nRUNNING\nCOMPLETING\nCONFIGURING\nCOMPLETED\nFAILED\n\n");
  EXPECT_EQ(c.running, 3);
  EXPECT_EQ(c.pending, 2);
  const QueueCounts none = ParseSqueueStates("");
  EXPECT_EQ(none.running + none.pending, 0);
}

}  // namespace
}  // namespace aeroasis::campaign
