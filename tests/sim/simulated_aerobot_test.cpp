#include "aeroasis/sim/simulated_aerobot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "test_world.hpp"

namespace aeroasis {
namespace {

using testing::FlatWorldScenario;
using testing::MakeAerobot;

// Flies a go-to leg to a point `distance_m` along `heading_deg` and returns the arrival time.
double FlyLeg(SimulatedAerobot& v, double heading_deg, double distance_m, double airspeed_mps) {
  const Eigen::Vector2d d = UnitVectorOfHeading(heading_deg) * distance_m;
  const GeoPoint target = v.frame().ToGeo({d.x(), d.y(), v.truth().position_enu_m.z()});
  EXPECT_TRUE(v.GoTo({{target.lat_deg, target.lon_deg, 0.0}, airspeed_mps}).accepted);
  for (double t = v.truth().t; t < 4000; t += 0.5) {
    v.AdvanceTo(t);
    if (v.GetTelemetry().goto_arrived) return t;
  }
  return -1;
}

TEST(SimulatedAerobot, HeadwindLegTakesLongerByTheGroundSpeedRatio) {
  // The same 2 km leg with a 4 m/s wind behind and then against, at 8 m/s airspeed.
  ScenarioWorld tail = FlatWorldScenario(4.0, 270.0);  // from the west: eastbound is downwind
  tail.start_heading_deg = 90.0;
  ScenarioWorld head = tail;
  head.start_heading_deg = 270.0;
  auto downwind = MakeAerobot(tail, 6000);
  auto upwind = MakeAerobot(head, 6000);
  const double t_tail = FlyLeg(*downwind, 90.0, 2000.0, 8.0);
  const double t_head = FlyLeg(*upwind, 270.0, 2000.0, 8.0);
  ASSERT_GT(t_tail, 0);
  ASSERT_GT(t_head, 0);
  EXPECT_NEAR(t_tail, 2000.0 / 12.0, 1.5);
  EXPECT_NEAR(t_head, 2000.0 / 4.0, 3.0);
  EXPECT_NEAR(t_head / t_tail, 3.0, 0.1);
}

TEST(SimulatedAerobot, CrabsIntoACrosswindAndStillArrives) {
  ScenarioWorld s = FlatWorldScenario(4.0, 180.0);  // from the south, flying east
  auto v = MakeAerobot(s, 6000);
  const double t = FlyLeg(*v, 90.0, 1500.0, 8.0);
  ASSERT_GT(t, 0);
  // Ground speed along track is sqrt(8^2 - 4^2) = 6.93 m/s once crabbed.
  EXPECT_NEAR(t, 1500.0 / std::sqrt(48.0), 8.0);
  EXPECT_LT(std::abs(v->truth().position_enu_m.y()), 30.0);
}

TEST(SimulatedAerobot, LandedItStaysWhereItLandedDrawsNothingAndRefusesCommands) {
  ScenarioWorld s = FlatWorldScenario(5.0, 270.0);
  auto v = MakeAerobot(s, 6000);
  ASSERT_TRUE(v->Hold().accepted);
  v->AdvanceTo(60.0);
  ASSERT_TRUE(v->Land().accepted);
  const Eigen::Vector3d at = v->truth().position_enu_m;
  const double soc = v->truth().battery_soc;
  v->AdvanceTo(1200.0);
  EXPECT_EQ(v->GetTelemetry().mode, GuidanceMode::kLanded);
  EXPECT_LT((v->truth().position_enu_m - at).norm(), 1e-9) << "the wind moved a landed aerobot";
  EXPECT_EQ(v->truth().battery_soc, soc);
  EXPECT_FALSE(v->GoTo({v->frame().origin(), 8.0}).accepted);
  EXPECT_FALSE(v->StationKeep({v->frame().origin(), 50.0}).accepted);
  EXPECT_FALSE(v->Hold().accepted);
  EXPECT_FALSE(v->Land().accepted);
}

TEST(SimulatedAerobot, RefusesOptionsOutOfRangeNamingTheField) {
  const ScenarioWorld s = FlatWorldScenario(0.0, 0.0);
  SimulatedAerobotOptions o;
  o.integration_step_s = 0;
  const auto made =
      SimulatedAerobot::FromScenario(s, testing::FlatTerrain(LocalFrame(s.origin, s.body)), o);
  ASSERT_FALSE(made);
  EXPECT_NE(made.error().message.find("integration_step_s"), std::string::npos)
      << made.error().message;
}

TEST(SimulatedAerobot, EnergyDrawnMatchesThePowerModel) {
  ScenarioWorld s = FlatWorldScenario(0.0, 0.0);
  auto v = MakeAerobot(s, 20000);
  ASSERT_TRUE(v->Hold().accepted);  // steady 8 m/s, level
  v->AdvanceTo(600.0);
  const VehicleProfile& p = v->profile();
  const double altitude_m = s.start_altitude_m;
  const double expected_wh = p.FlightPowerW(8.0, altitude_m, 0.0) * 600.0 / 3600.0;
  EXPECT_NEAR(v->truth().energy_used_wh, expected_wh, 0.01 * expected_wh);
  EXPECT_NEAR(v->truth().battery_soc, 1.0 - expected_wh / p.battery_capacity_wh, 1e-3);
  // Propulsion power rises with the cube of airspeed: 13 m/s costs over four times 8 m/s.
  EXPECT_GT(p.PropulsionPowerW(13.0, altitude_m), 4.0 * p.PropulsionPowerW(8.0, altitude_m));
  // About an hour of battery at cruise, as the JPL aerobot.
  const double endurance_min = p.battery_capacity_wh / p.FlightPowerW(8.0, altitude_m, 0) * 60;
  EXPECT_NEAR(endurance_min, 60.0, 6.0);
}

// Holding station in gusty, shifting winds draws what the profile's hold power says of the wind
// at the aerobot: the planner's baseline is the simulator's truth, not a guess on either side.
// Field-demo's winds (5 m/s, 1.2 m/s gusts over 25 s, fronts), six seeds of 30 minutes each.
TEST(SimulatedAerobot, HoldingStationDrawsTheProfilesHoldPowerInGustyWinds) {
  double truth_w = 0, model_w = 0;
  long samples = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    ScenarioWorld s = FlatWorldScenario(5.0, 265.0);
    s.wind.gust_stddev_mps = 1.2;
    s.wind.gust_timescale_s = 25;
    s.wind.spatial_variation_mps = 1.0;
    s.wind.spatial_scale_m = 2500;
    s.wind.shift_interval_s = 600;
    s.wind.shift_stddev_deg = 15;
    s.seed = seed;
    auto v = MakeAerobot(s, 4000);
    ASSERT_TRUE(v->StationKeep({s.origin, v->profile().station_keep_radius_m}).accepted);
    for (int t = 1; t <= 1800; ++t) {
      v->AdvanceTo(t);
      if (t < 120) continue;  // on station first
      truth_w += v->truth().power_w;
      const double altitude_m = s.origin.alt_m + v->truth().position_enu_m.z();
      model_w += v->profile().HoldPowerW(v->truth().wind_enu_mps.head<2>().norm(), altitude_m);
      ++samples;
    }
  }
  truth_w /= static_cast<double>(samples);
  model_w /= static_cast<double>(samples);
  std::printf("holding: truth %.2f W, the profile's hold power %.2f W (ratio %.4f)\n", truth_w,
              model_w, model_w / truth_w);
  EXPECT_NEAR(model_w / truth_w, 1.0, 0.02)
      << "truth " << truth_w << " W, model " << model_w << " W";
}

TEST(SimulatedAerobot, TitanRadioisotopePowerChargesAtCruiseAndBatteryCoversSprints) {
  ScenarioWorld s = FlatWorldScenario(0.0, 0.0);
  s.vehicle_profile = "titan-aerobot";
  s.body = Ellipsoid::Titan();
  s.origin = {-10.0, 167.0, 0.0};
  s.start_altitude_m = 6000;
  s.start_airspeed_mps = 3.0;
  auto v = MakeAerobot(s, 50000);
  const VehicleProfile& p = v->profile();
  EXPECT_NEAR(p.gravity_mps2, 1.352, 1e-3);
  EXPECT_GT(p.AirDensityKgpm3(6000), 3.0 * 1.225);
  ASSERT_TRUE(v->Hold().accepted);
  v->AdvanceTo(3600.0);
  const double drain_w = p.FlightPowerW(3.0, 6000, 0) - p.rtg_power_w;
  ASSERT_GT(drain_w, 0);
  EXPECT_NEAR(v->truth().battery_soc, 1.0 - drain_w / p.battery_capacity_wh, 2e-3);
  // At cruise the RTG covers the load, so the battery recharges.
  EXPECT_LT(p.FlightPowerW(p.cruise_airspeed_mps, 6000, 0), p.rtg_power_w);
}

TEST(SimulatedAerobot, RejectsCommandsOutsideItsEnvelopeWithAReason) {
  auto v = MakeAerobot(FlatWorldScenario(0, 0));
  const GeoPoint near{34.601, -117.38, 0.0};
  CommandAck ack = v->GoTo({near, 20.0});
  EXPECT_FALSE(ack.accepted);
  EXPECT_NE(ack.reason.find("airspeed"), std::string::npos) << ack.reason;
  ack = v->GoTo({{std::nan(""), -117.38, 0.0}, 8.0});
  EXPECT_FALSE(ack.accepted);
  ack = v->ChangeAltitude({850.0 + 5000.0, 0.0});
  EXPECT_FALSE(ack.accepted);
  EXPECT_NE(ack.reason.find("envelope"), std::string::npos) << ack.reason;
  ack = v->StationKeep({near, -1.0});
  EXPECT_FALSE(ack.accepted);
  EXPECT_TRUE(v->GoTo({near, 0.0}).accepted);
}

TEST(SimulatedAerobot, ClimbsToACommandedAltitudeAtTheRateLimit) {
  auto v = MakeAerobot(FlatWorldScenario(0, 0));
  ASSERT_TRUE(v->ChangeAltitude({1150.0, 1.0}).accepted);
  v->AdvanceTo(50.0);
  const double climbed = v->frame().ToGeo(v->truth().position_enu_m).alt_m - 1050.0;
  EXPECT_NEAR(climbed, 50.0, 2.0);
  v->AdvanceTo(200.0);
  EXPECT_NEAR(v->frame().ToGeo(v->truth().position_enu_m).alt_m, 1150.0, 1.0);
}

TEST(SimulatedAerobot, StationKeepsWithinItsRadiusInWind) {
  auto v = MakeAerobot(FlatWorldScenario(3.0, 300.0));
  const GeoPoint centre = v->frame().ToGeo({200, 100, 0});
  ASSERT_TRUE(v->StationKeep({centre, 50.0}).accepted);
  double worst = 0;
  for (double t = 0; t < 900; t += 1.0) {
    v->AdvanceTo(t);
    if (t > 300)
      worst =
          std::max(worst, (v->truth().position_enu_m.head<2>() - Eigen::Vector2d(200, 100)).norm());
  }
  EXPECT_LT(worst, 50.0);
}

TEST(SimulatedAerobot, GpsDropsOutAndComesBackWhileOtherSensorsKeepReporting) {
  auto v = MakeAerobot(FlatWorldScenario(2.0, 0.0));
  v->AdvanceTo(10.0);
  ASSERT_TRUE(v->GetTelemetry().sensors.gps);
  v->InjectGpsOutage(20.0);
  v->AdvanceTo(15.0);
  const Telemetry out = v->GetTelemetry();
  EXPECT_FALSE(out.sensors.gps);
  EXPECT_TRUE(out.sensors.compass_heading_deg);
  EXPECT_TRUE(out.sensors.baro_altitude_m);
  EXPECT_TRUE(out.sensors.laser_height_agl_m);
  EXPECT_TRUE(out.sensors.anemometer);
  v->AdvanceTo(31.0);
  ASSERT_TRUE(v->GetTelemetry().sensors.gps);
}

TEST(SimulatedAerobot, SensorsMeasureTheTrueStateWithinTheirNoise) {
  auto v = MakeAerobot(FlatWorldScenario(3.0, 45.0));
  ASSERT_TRUE(v->Hold().accepted);
  double gps_err2 = 0, agl_err = 0, airspeed_err = 0;
  int n = 0;
  for (double t = 1; t <= 200; t += 1.0, ++n) {
    v->AdvanceTo(t);
    const Telemetry tm = v->GetTelemetry();
    const Eigen::Vector3d gps = v->frame().ToEnu(tm.sensors.gps->position);
    gps_err2 += (gps - v->truth().position_enu_m).head<2>().squaredNorm();
    agl_err += std::abs(*tm.sensors.laser_height_agl_m - v->truth().height_agl_m);
    airspeed_err += std::abs(tm.sensors.anemometer->airspeed_mps - v->truth().airspeed_mps);
  }
  EXPECT_LT(std::sqrt(gps_err2 / n), 3.0 * 2.0);  // gps_noise_m 2 by default
  EXPECT_LT(agl_err / n, 0.5);
  EXPECT_LT(airspeed_err / n, 0.5);
}

TEST(SimulatedAerobot, SameSeedFliesTheSameFlight) {
  ScenarioWorld s = FlatWorldScenario(5.0, 250.0);
  s.wind.gust_stddev_mps = 1.0;
  auto a = MakeAerobot(s), b = MakeAerobot(s);
  const GeoPoint target{34.605, -117.372, 0.0};
  a->GoTo({target, 9.0});
  b->GoTo({target, 9.0});
  a->AdvanceTo(120.0);
  b->AdvanceTo(120.0);
  EXPECT_EQ(a->truth().position_enu_m, b->truth().position_enu_m);
  EXPECT_EQ(a->GetTelemetry().sensors.gps->position.lat_deg,
            b->GetTelemetry().sensors.gps->position.lat_deg);
}

TEST(SimulatedAerobot, CapturesFromBothCamerasWithIntrinsicsAndSensorMetadata) {
  auto v = MakeAerobot(FlatWorldScenario(0, 0));
  v->AdvanceTo(1.0);
  auto nav = v->Capture(CameraId::kNavigation);
  ASSERT_TRUE(nav);
  EXPECT_EQ(nav->image.width, 160);
  EXPECT_EQ(nav->image.channels, 1);
  ASSERT_TRUE(nav->metadata.intrinsics);
  EXPECT_EQ(nav->metadata.intrinsics->width_px, 160);
  auto sci = v->Capture(CameraId::kScience);
  ASSERT_TRUE(sci);
  EXPECT_EQ(sci->image.channels, 3);
  EXPECT_EQ(sci->metadata.camera, CameraId::kScience);
  ASSERT_TRUE(sci->metadata.height_agl_m);
  EXPECT_NEAR(*sci->metadata.height_agl_m, 200.0, 2.0);
  // Over the albedo gradient the image is not blank.
  int lo = 255, hi = 0;
  for (auto p : sci->image.pixels) lo = std::min<int>(lo, p), hi = std::max<int>(hi, p);
  EXPECT_GT(hi - lo, 10);
}

// Fault injection: a failed camera gives errors, never frames, for its time only.
TEST(SimulatedAerobot, AFailedCameraReturnsErrorsForItsDurationWhileTheOtherCameraAndSensorsGoOn) {
  auto v = MakeAerobot(FlatWorldScenario(2.0, 0.0));
  v->AdvanceTo(10.0);
  ASSERT_TRUE(v->Capture(CameraId::kNavigation));
  v->InjectCameraFailure(CameraId::kNavigation, 30.0);
  v->AdvanceTo(20.0);
  EXPECT_TRUE(v->CameraFailed(CameraId::kNavigation));
  EXPECT_FALSE(v->CameraFailed(CameraId::kScience));
  const double energy_before_wh = v->truth().energy_used_wh;
  auto failed = v->Capture(CameraId::kNavigation);
  ASSERT_FALSE(failed);
  EXPECT_NE(failed.error().message.find("navigation camera"), std::string::npos)
      << failed.error().message;
  EXPECT_NE(failed.error().message.find("t=10.0"), std::string::npos) << failed.error().message;
  EXPECT_NE(failed.error().message.find("until t=40.0"), std::string::npos)
      << failed.error().message;
  EXPECT_EQ(v->truth().energy_used_wh, energy_before_wh);  // nothing exposed, nothing drawn
  EXPECT_TRUE(v->Capture(CameraId::kScience));
  const Telemetry tm = v->GetTelemetry();
  EXPECT_TRUE(tm.sensors.gps && tm.sensors.imu && tm.sensors.compass_heading_deg &&
              tm.sensors.laser_height_agl_m && tm.sensors.anemometer);
  v->AdvanceTo(40.5);
  EXPECT_FALSE(v->CameraFailed(CameraId::kNavigation));
  EXPECT_TRUE(v->Capture(CameraId::kNavigation));
}

TEST(SimulatedAerobot, ACameraFailedForGoodNeverComesBack) {
  auto v = MakeAerobot(FlatWorldScenario(0.0, 0.0));
  v->InjectCameraFailure(CameraId::kScience, std::numeric_limits<double>::infinity());
  v->AdvanceTo(3000.0);
  auto failed = v->Capture(CameraId::kScience);
  ASSERT_FALSE(failed);
  EXPECT_NE(failed.error().message.find("for good"), std::string::npos) << failed.error().message;
  EXPECT_TRUE(v->Capture(CameraId::kNavigation));
}

TEST(SimulatedAerobot, AGustAboveTheMaximumAirspeedBlowsItOffStationUntilTheGustEnds) {
  auto v = MakeAerobot(FlatWorldScenario(0.0, 0.0), 20000);
  const GeoPoint centre = v->frame().ToGeo({0, 0, 0});
  ASSERT_TRUE(v->StationKeep({centre, 50.0}).accepted);
  v->AdvanceTo(60.0);
  const double max_airspeed_mps = v->profile().max_airspeed_mps;
  const double gust_mps = max_airspeed_mps + 7.0;
  v->InjectGust(gust_mps, 270.0, 120.0);  // from the west: blown east
  v->AdvanceTo(100.0);
  EXPECT_NEAR(v->truth().wind_enu_mps.x(), gust_mps, 1e-6);
  EXPECT_NEAR(v->truth().wind_enu_mps.y(), 0.0, 1e-6);
  v->AdvanceTo(180.0);
  // Flying flat out into it, it still goes downwind at least the excess over the gust's last
  // 100 s (the first seconds turn it into the wind).
  const double blown_east_m = v->truth().position_enu_m.x();
  EXPECT_GT(blown_east_m, 0.8 * (gust_mps - max_airspeed_mps) * 100.0);
  EXPECT_LE(v->truth().airspeed_mps, max_airspeed_mps);
  v->AdvanceTo(181.0);
  EXPECT_NEAR(v->truth().wind_enu_mps.norm(), 0.0, 1e-6);
  // The gust over, station keeping brings it back.
  v->AdvanceTo(900.0);
  EXPECT_LT(v->truth().position_enu_m.head<2>().norm(), 100.0);
}

}  // namespace
}  // namespace aeroasis
