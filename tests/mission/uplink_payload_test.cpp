// An uplinked payload parsed as the aerobot acts on it (ParseUplinkPayload), the same check the
// ground runs before signing: ground goals only, withdrawals by id and reason.
#include <gtest/gtest.h>

#include <string>

#include "aeroasis/mission/uplink_inbox.hpp"

namespace aeroasis {
namespace {

TEST(UplinkPayload, AGoalFileGivesTheGroundsGoals) {
  auto payload = ParseUplinkPayload(
      UplinkPayloadKind::kGoals,
      "goals:\n  - {id: uplinked-1, lat_deg: 34.601, lon_deg: -117.379, priority: 8}\n", "goals");
  ASSERT_TRUE(payload) << payload.error().message;
  ASSERT_EQ(payload->goals.size(), 1u);
  EXPECT_EQ(payload->goals[0].id, "uplinked-1");
  EXPECT_EQ(payload->goals[0].origin, GoalOrigin::kGround);
  EXPECT_TRUE(payload->withdrawals.empty());
}

TEST(UplinkPayload, AnOnboardGoalIsRefusedNamingTheSourceAndTheGoal) {
  auto payload = ParseUplinkPayload(UplinkPayloadKind::kGoals,
                                    "goals:\n  - {id: sneaky, lat_deg: 34.6, lon_deg: -117.38, "
                                    "priority: 8, origin: onboard}\n",
                                    "plan.yaml");
  ASSERT_FALSE(payload);
  EXPECT_NE(payload.error().message.find("plan.yaml: goal 'sneaky': origin: expected ground"),
            std::string::npos)
      << payload.error().message;
}

TEST(UplinkPayload, AWithdrawalGivesIdsAndReasonsAndABadOneNamesTheField) {
  auto payload =
      ParseUplinkPayload(UplinkPayloadKind::kWithdrawGoals,
                         "withdraw:\n  - {id: g-2, reason: \"cloud cover\"}\n", "withdraw");
  ASSERT_TRUE(payload) << payload.error().message;
  ASSERT_EQ(payload->withdrawals.size(), 1u);
  EXPECT_EQ(payload->withdrawals[0].goal_id, "g-2");
  EXPECT_EQ(payload->withdrawals[0].reason, "cloud cover");
  EXPECT_TRUE(payload->goals.empty());
  auto bad = ParseUplinkPayload(UplinkPayloadKind::kWithdrawGoals, "withdraw:\n  - {reason: x}\n",
                                "withdraw");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("withdraw"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace aeroasis
