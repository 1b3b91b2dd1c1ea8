#include "aeroasis/mission/scenario.hpp"

#include <gtest/gtest.h>

#include <string>

#include "common/edited_text.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

constexpr const char* kMinimal = R"(
name: tiny
vehicle: jpl-field-aerobot
duration_s: 60
origin: {lat_deg: 34.6, lon_deg: -117.38, alt_m: 850}
start: {alt_m: 1000}
terrain: {source: generated, style: mojave, extent_m: 500, resolution_m: 2}
wind: {mean_speed_mps: 3, from_direction_deg: 270}
cameras:
  navigation: {width_px: 320, height_px: 240}
  science: {}
route:
  - {id: a, kind: image, lat_deg: 34.601, lon_deg: -117.379, tolerance_m: 20}
)";

std::string With(const std::string& from, const std::string& to) {
  return testing::EditedText(kMinimal, from, to);
}

TEST(Scenario, EmbeddedScenariosAllLoad) {
  const auto names = EmbeddedScenarioNames();
  ASSERT_GE(names.size(), 2u);
  for (const auto& name : names) {
    auto s = LoadScenario(name);
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_EQ(s->name, name);
    EXPECT_FALSE(s->route.empty());
  }
  auto titan = LoadScenario("titan-huygens");
  ASSERT_TRUE(titan);
  EXPECT_EQ(titan->vehicle_profile, "titan-aerobot");
  EXPECT_NEAR(titan->body.equatorial_radius_m, 2574730.0, 1.0);
  EXPECT_NEAR(titan->start_altitude_m, 6000.0, 1.0);
}

TEST(Scenario, MinimalFileGetsDocumentedDefaults) {
  auto s = ParseScenario(kMinimal, "tiny.yaml");
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->nav_camera.width_px, 320);
  EXPECT_EQ(s->science_camera.channels, 3);
  EXPECT_EQ(s->route.at(0).kind, ScriptedActivity::Kind::kImage);
  EXPECT_DOUBLE_EQ(s->route.at(0).tolerance_m, 20.0);
}

struct BadCase {
  std::string from, to, field;
};

TEST(Scenario, RejectsBadFieldsNamingFileAndField) {
  const BadCase cases[] = {
      {"mean_speed_mps: 3", "mean_speed_mps: fast", "wind.mean_speed_mps"},
      {"mean_speed_mps: 3", "mean_speed_mps: nan", "wind.mean_speed_mps"},
      {"lat_deg: 34.6,", "lat_deg: 134.6,", "origin.lat_deg"},
      {"vehicle: jpl-field-aerobot", "vehicle: zeppelin", "vehicle"},
      {"duration_s: 60\n", "", "duration_s"},
      {"style: mojave", "style: mojave, colour: red", "terrain.colour"},
      {"tolerance_m: 20", "tolerance_m: -5", "route[0].tolerance_m"},
      {"kind: image", "kind: dance", "route[0].kind"},
      {"width_px: 320", "width_px: 32.5", "cameras.navigation.width_px"},
      {"route:", "mission: {home_tolerance_m: 0}\nroute:", "mission.home_tolerance_m"},
      {"route:", "mission: {downlink: [{start_s: 5, end_s: 5, rate_kbps: 8}]}\nroute:",
       "mission.downlink[0].end_s"},
      {"route:", "goals: []\nmissions: {}\nroute:", "missions"},
  };
  for (const auto& c : cases) {
    auto s = ParseScenario(With(c.from, c.to), "bad.yaml");
    ASSERT_FALSE(s) << "accepted: " << c.to;
    const std::string& msg = s.error().message;
    EXPECT_EQ(msg.rfind("bad.yaml: ", 0), 0u) << msg;
    EXPECT_NE(msg.find(c.field), std::string::npos) << msg;
  }
}

TEST(Scenario, RejectsYamlSyntaxErrorsWithLine) {
  auto s = ParseScenario("name: x\nwind: {mean_speed_mps: [1,\n", "broken.yaml");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("broken.yaml: line"), std::string::npos) << s.error().message;
}

TEST(Scenario, UnknownNameListsTheEmbeddedOnes) {
  auto s = LoadScenario("no-such-scenario");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("field-demo"), std::string::npos) << s.error().message;
}

TEST(LoadScenario, NamesAFolderGivenWhereAFileIsExpected) {
  const testing::UniqueTempDir tmp("scenario_folder_as_file");
  auto scenario = LoadScenario(tmp.path().string());
  ASSERT_FALSE(scenario);
  EXPECT_NE(scenario.error().message.find("is a folder, expected a file"), std::string::npos)
      << scenario.error().message;
}

}  // namespace
}  // namespace aeroasis
