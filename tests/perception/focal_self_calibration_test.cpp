// The last resort of the intrinsics (perception/focal_self_calibration.hpp) on real flights: it
// must give the focal length the navigation needs -- the one that, with the altimeter's heights,
// turns image shifts into the metres the GPS flew -- which the navigator also learns, with GPS,
// as its IBME scale (true displacement / IBME displacement = fx used / fx needed).
#include "aeroasis/perception/focal_self_calibration.hpp"

#include <gtest/gtest.h>

#include <string>

#include "aeroasis/perception/visual_navigator.hpp"
#include "common/shared_data.hpp"

namespace aeroasis {
namespace {

// The focal length the navigator's IBME scale implies after the first `frames` frames with GPS.
double FocalLengthTheGpsImplies(ReplayVehicle& vehicle, std::size_t frames) {
  VisualNavigatorOptions options;  // GPS throughout; the flight's own (EXIF) intrinsics
  options.max_loop_closures_per_frame = 0;
  options.max_loop_closures_when_coasting = 0;
  options.registration.fine_sift_fallback = false;
  auto navigator = VisualNavigator::Create(vehicle.frame(), options);
  EXPECT_TRUE(navigator) << navigator.error().message;
  if (!navigator) return 0;
  double scale = 1;
  for (std::size_t i = 0; i < frames; ++i) {
    vehicle.AdvanceTo(vehicle.FrameTime(i));
    auto image = vehicle.Capture(CameraId::kNavigation);
    if (!image) continue;
    auto report = navigator->ProcessFrame(*image, vehicle.GetTelemetry());
    if (report) scale = report->solution.ibme_scale;
  }
  return vehicle.flight().intrinsics->fx_px / scale;
}

// Seneca's EXIF figure (693 px, the README's 694: the 3600 px originals taken as a resize of the
// camera's 4000 px frame) is not what its altimeter heights need: with GPS the navigator fits an
// IBME scale of about 0.82 to it (848 px). The self-calibration must find the latter, within the
// IBME scale's sigma after a flight (a few per cent): 5 %.
TEST(FocalSelfCalibration, SenecaGivesTheFocalLengthItsGpsGivesTheNavigator) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  auto vehicle = ReplayVehicle::Open(testing::SharedDataPath("aerial/seneca_a"));
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  const auto calibrated = SelfCalibrateFocalLength(*vehicle, FocalSelfCalibrationOptions{});
  ASSERT_TRUE(calibrated) << calibrated.error().message;
  EXPECT_EQ(calibrated->intrinsics.width_px, 1000);
  EXPECT_EQ(calibrated->intrinsics.height_px, 750);
  EXPECT_GE(calibrated->pairs, FocalSelfCalibrationOptions{}.min_pairs);
  const double implied = FocalLengthTheGpsImplies(*vehicle, vehicle->frame_count());
  EXPECT_NEAR(calibrated->intrinsics.fx_px, implied, 0.05 * implied)
      << calibrated->note << "; the GPS implies " << implied << " px";
}

TEST(FocalSelfCalibration, AFlightWithoutAnAltimeterIsRefusedSayingSo) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/caliterra");
  auto vehicle = ReplayVehicle::Open(testing::SharedDataPath("aerial/caliterra"));
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  const auto calibrated = SelfCalibrateFocalLength(*vehicle, FocalSelfCalibrationOptions{});
  ASSERT_FALSE(calibrated);
  EXPECT_NE(calibrated.error().message.find("no height above ground"), std::string::npos)
      << calibrated.error().message;
  EXPECT_NE(calibrated.error().message.find("caliterra"), std::string::npos)
      << calibrated.error().message;
}

TEST(FocalSelfCalibration, OptionsOutOfRangeAreRefusedNamingTheField) {
  FocalSelfCalibrationOptions options;
  options.max_spread = -1;
  const Status s = options.Validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("max_spread"), std::string::npos) << s.error().message;
}

}  // namespace
}  // namespace aeroasis
