// Progress lines of a long campaign: counts, the time left, and how often a line comes.
#include "aeroasis/campaign/progress.hpp"

#include <gtest/gtest.h>

namespace aeroasis::campaign {
namespace {

TEST(Progress, TheLineSaysDoneRunningFailedAndTheTimeLeftFromThePaceSoFar) {
  EXPECT_EQ(ProgressLine({10, 2, 2, 1}, 30),
            "2/10 tasks done, 2 running, 1 failed; 30s elapsed, about 1m10s left");
  EXPECT_EQ(ProgressLine({10, 0, 2, 0}, 5), "0/10 tasks done, 2 running, 0 failed; 5s elapsed");
  EXPECT_EQ(ProgressLine({300, 100, 4, 0}, 3600),
            "100/300 tasks done, 4 running, 0 failed; 1h00m elapsed, about 2h00m left");
  EXPECT_EQ(ProgressLine({4, 4, 0, 0}, 61), "4/4 tasks done, 0 running, 0 failed; 1m01s elapsed");
}

TEST(Progress, LinesComeAtMostEveryIntervalAndOnlyWhenSomethingChangedOrAMinutePassed) {
  ProgressReporter r(5);
  EXPECT_TRUE(r.Update({10, 0, 2, 0}, 0));
  EXPECT_FALSE(r.Update({10, 1, 2, 0}, 3)) << "too soon";
  EXPECT_TRUE(r.Update({10, 1, 2, 0}, 6));
  EXPECT_FALSE(r.Update({10, 1, 2, 0}, 30)) << "nothing changed";
  EXPECT_TRUE(r.Update({10, 1, 2, 0}, 67)) << "a heartbeat through a long task";
  EXPECT_TRUE(r.Update({10, 10, 0, 0}, 68, /*force=*/true)) << "the last line always comes";
}

}  // namespace
}  // namespace aeroasis::campaign
