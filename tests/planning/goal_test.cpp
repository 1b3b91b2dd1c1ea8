#include "aeroasis/planning/goal.hpp"

#include <gtest/gtest.h>

namespace aeroasis {
namespace {

constexpr const char* kGoals = R"(goals:
  - {id: crater-rim, lat_deg: 34.60, lon_deg: -117.37, priority: 5, tolerance_m: 25}
  - {id: dune-survey, lat_deg: 34.61, lon_deg: -117.39, priority: 2, kind: survey, duration_s: 120,
     window_open_s: 600, window_close_s: 1500, energy_wh: 1.5, storage_mb: 40}
)";

TEST(GoalFile, ReadsGoalsWithDefaultsAndOptionalFields) {
  auto goals = ParseGoalFile(kGoals, "goals.yaml");
  ASSERT_TRUE(goals) << goals.error().message;
  ASSERT_EQ(goals->size(), 2u);
  const ObservationGoal& a = (*goals)[0];
  EXPECT_EQ(a.kind, ObservationKind::kImage);
  EXPECT_EQ(a.origin, GoalOrigin::kGround);
  EXPECT_FALSE(a.window_open_s);
  const ObservationGoal& b = (*goals)[1];
  EXPECT_EQ(b.kind, ObservationKind::kLowAltitudeSurvey);
  EXPECT_DOUBLE_EQ(*b.window_open_s, 600.0);
  EXPECT_DOUBLE_EQ(b.storage_bytes, 40e6);
}

TEST(GoalFile, RejectsBadGoalsNamingFileAndField) {
  const std::pair<std::string, std::string> cases[] = {
      {"  - {id: x, lat_deg: 34.6, priority: 1}\n", "goals[0].lon_deg"},
      {"  - {id: x, lat_deg: 94.6, lon_deg: 1, priority: 1}\n", "goals[0].lat_deg"},
      {"  - {id: x, lat_deg: 34.6, lon_deg: 1, priority: 1, duration_s: -5}\n",
       "goals[0].duration_s"},
      {"  - {id: x, lat_deg: 34.6, lon_deg: 1, priority: 0}\n", "goals[0].priority"},
      {"  - {id: x, lat_deg: 34.6, lon_deg: 1, priority: 1, window_open_s: 50, window_close_s: "
       "10}\n",
       "goals[0].window_close_s"},
      {"  - {id: x, lat_deg: 34.6, lon_deg: 1, priority: 1, colour: red}\n", "goals[0].colour"},
      {"  - {lat_deg: 34.6, lon_deg: 1, priority: 1}\n", "goals[0].id"},
  };
  for (const auto& [line, field] : cases) {
    auto goals = ParseGoalFile("goals:\n" + line, "bad-goals.yaml");
    ASSERT_FALSE(goals) << line;
    EXPECT_NE(goals.error().message.find("bad-goals.yaml: " + field), std::string::npos)
        << goals.error().message;
  }
  auto dup = ParseGoalFile(
      "goals:\n  - {id: a, lat_deg: 1, lon_deg: 1, priority: 1}\n  - {id: a, lat_deg: 1, "
      "lon_deg: 1, priority: 1}\n",
      "dup.yaml");
  ASSERT_FALSE(dup);
  EXPECT_NE(dup.error().message.find("goals[1].id"), std::string::npos) << dup.error().message;
  EXPECT_FALSE(LoadGoalFile("/nonexistent/goals.yaml"));
}

TEST(GoalWithdrawals, ReadsIdsAndReasonsAndNamesTheFieldOfEveryMistake) {
  auto w = ParseGoalWithdrawals(
      "withdraw:\n  - {id: g1, reason: cloud cover}\n  - {id: g2, reason: done}\n", "w.yaml");
  ASSERT_TRUE(w) << w.error().message;
  ASSERT_EQ(w->size(), 2u);
  EXPECT_EQ((*w)[0].goal_id, "g1");
  EXPECT_EQ((*w)[0].reason, "cloud cover");
  for (const auto& [text, field] : std::vector<std::pair<std::string, std::string>>{
           {"withdraw:\n  - {reason: x}\n", "withdraw[0].id"},
           {"withdraw:\n  - {id: g1}\n", "withdraw[0].reason"},
           {"withdraw:\n  - {id: g1, reason: a}\n  - {id: g1, reason: b}\n", "withdraw[1].id"},
           {"withdraw:\n  - {id: g1, reason: a, when: now}\n", "withdraw[0].when"},
           {"goals: []\n", "withdraw"}}) {
    auto bad = ParseGoalWithdrawals(text, "w.yaml");
    ASSERT_FALSE(bad) << text;
    EXPECT_NE(bad.error().message.find("w.yaml: " + field), std::string::npos)
        << bad.error().message;
  }
}

}  // namespace
}  // namespace aeroasis
