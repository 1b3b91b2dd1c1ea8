#include "aeroasis/sim/scenario_world.hpp"

#include <gtest/gtest.h>

#include <string>

#include "common/edited_text.hpp"

namespace aeroasis {
namespace {

constexpr const char* kWorld = R"(
name: tiny-world
vehicle: titan-aerobot
body: titan
origin: {lat_deg: -10.2, lon_deg: -167.7}
start: {alt_m: 6000, heading_deg: 45}
terrain: {source: generated, style: titan, extent_m: 500, resolution_m: 2}
wind: {mean_speed_mps: 1, from_direction_deg: 90}
cameras:
  navigation: {width_px: 320, height_px: 240}
  science: {}
)";

std::string With(const std::string& from, const std::string& to) {
  return testing::EditedText(kWorld, from, to);
}

TEST(ScenarioWorld, AWorldFileGetsTheFieldsItGivesAndTheDocumentedDefaults) {
  auto w = ParseScenarioWorld(kWorld, "world.yaml");
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_EQ(w->source, "world.yaml");
  EXPECT_EQ(w->vehicle_profile, "titan-aerobot");
  EXPECT_NEAR(w->body.equatorial_radius_m, 2574730.0, 1.0);
  EXPECT_DOUBLE_EQ(w->start_altitude_m, 6000);
  EXPECT_DOUBLE_EQ(w->start_heading_deg, 45);
  EXPECT_EQ(w->nav_camera.width_px, 320);
  EXPECT_EQ(w->science_camera.width_px, 1024);  // the science camera's defaults
  EXPECT_EQ(w->science_camera.channels, 3);
  EXPECT_DOUBLE_EQ(w->sensors.gps_noise_m, SensorSpec{}.gps_noise_m);
}

TEST(ScenarioWorld, BadWorldFieldsAndTheMissionsKeysInAWorldFileNameFileAndField) {
  struct BadCase {
    std::string yaml, field;
  };
  const BadCase cases[] = {
      {With("from_direction_deg: 90", "from_direction_deg: 400"), "wind.from_direction_deg"},
      {With("body: titan", "body: mars"), "body"},
      {With("extent_m: 500", "extent_m: 500, relief: 3"), "terrain.relief"},
      {std::string(kWorld) + "sensors: {gps_noise_m: -1}\n", "sensors.gps_noise_m"},
      // The mission's keys are read by mission/, never by a world-only reader.
      {std::string(kWorld) + "duration_s: 60\n", "duration_s"},
      {std::string(kWorld) + "goals: []\n", "goals"},
  };
  for (const BadCase& c : cases) {
    auto w = ParseScenarioWorld(c.yaml, "bad.yaml");
    ASSERT_FALSE(w) << "accepted: " << c.yaml;
    EXPECT_EQ(w.error().message.rfind("bad.yaml: ", 0), 0u) << w.error().message;
    EXPECT_NE(w.error().message.find(c.field), std::string::npos) << w.error().message;
  }
}

}  // namespace
}  // namespace aeroasis
