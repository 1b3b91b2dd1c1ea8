// The coarse SIFT tier's record (perception/src/registration_tier_record.hpp): left out once a
// window of tries rescued too few, probed while left out, taken back when probes rescue again.
#include "registration_tier_record.hpp"

#include <gtest/gtest.h>

namespace aeroasis::registration_internal {
namespace {

TEST(RegistrationTierRecord, TriesEveryPairUntilItsWindowIsFull) {
  TierRecord record(0.1, 4, 8);
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(record.WouldTry()) << i;
    EXPECT_FALSE(record.LeftOut());
    record.Tried(false);
  }
  EXPECT_TRUE(record.LeftOut());
  EXPECT_DOUBLE_EQ(record.recent_rescue_rate(), 0.0);
  EXPECT_FALSE(record.WouldTry());
}

TEST(RegistrationTierRecord, StaysInWhileItRescuesEnough) {
  TierRecord record(0.25, 4, 8);
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(record.WouldTry()) << i;
    record.Tried(i % 4 == 0);  // one in four: at the floor
  }
  EXPECT_FALSE(record.LeftOut());
  EXPECT_EQ(record.tries(), 40);
  EXPECT_EQ(record.rescues(), 10);
  EXPECT_EQ(record.skipped(), 0);
}

TEST(RegistrationTierRecord, ProbesEveryNthPairWhileLeftOutAndComesBackOnRescues) {
  TierRecord record(0.3, 3, 4);
  for (int i = 0; i < 3; ++i) record.Tried(false);
  ASSERT_TRUE(record.LeftOut());
  // Three pairs skipped, the fourth probes.
  for (int i = 0; i < 3; ++i) {
    ASSERT_FALSE(record.WouldTry()) << i;
    record.Skipped();
  }
  ASSERT_TRUE(record.WouldTry());
  record.Tried(true);  // 1 of the last 3: 33 %, above the 30 % floor
  EXPECT_FALSE(record.LeftOut());
  EXPECT_TRUE(record.WouldTry());
  EXPECT_EQ(record.skipped(), 3);
  EXPECT_EQ(record.tries(), 4);
  EXPECT_EQ(record.rescues(), 1);
  // The window forgets: three more failures leave it out again.
  for (int i = 0; i < 3; ++i) record.Tried(false);
  EXPECT_TRUE(record.LeftOut());
}

}  // namespace
}  // namespace aeroasis::registration_internal
