#include "aeroasis/vehicle/replay_vehicle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

const std::string kAerialDir = std::string(AEROASIS_SHARED_DATA_DIR) + "/aerial";

// A fresh folder per test (common/temp_dir.hpp), removed afterwards.
struct TempDir : testing::UniqueTempDir {
  TempDir() : UniqueTempDir("replay_vehicle") {}
};

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

std::vector<char> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteJpeg(const std::string& path, int type = CV_8UC3) {
  cv::Mat image(24, 32, type);
  cv::randu(image, 0, 255);  // texture, so the JPEG has a real entropy-coded scan
  ASSERT_TRUE(cv::imwrite(path, image)) << path;
}

// A small flight heading north at 10 m/s, one frame a second.
void WriteNorthboundFlight(const TempDir& dir, int frames) {
  std::string csv = "filename,lat,lon,alt,timestamp,yaw,height_agl_m,airspeed_mps\n";
  const double lat_per_10_m = 10.0 / 111'200.0;  // ~10 m of latitude at 46 deg
  for (int i = 0; i < frames; ++i) {
    // Appending (not "f" + to_string(i)) sidesteps a GCC 12 -Wrestrict false positive.
    std::string name = "f";
    name += std::to_string(i);
    name += ".jpg";
    WriteJpeg(dir.File(name));
    char row[160];
    std::snprintf(row, sizeof(row), "%s,%.9f,7.0,100,2020-01-01T00:00:%02dZ,0,50,9.5\n",
                  name.c_str(), 46.0 + lat_per_10_m * i, i);
    csv += row;
  }
  WriteText(dir.File("poses.csv"), csv);
}

// A flight folder from its poses.csv text: one textured JPEG for each row's file name.
void WriteFlight(const TempDir& dir, const std::string& csv) {
  std::size_t line = csv.find('\n');  // past the header
  while (line != std::string::npos && line + 1 < csv.size()) {
    const std::size_t comma = csv.find(',', line + 1);
    WriteJpeg(dir.File(csv.substr(line + 1, comma - line - 1)));
    line = csv.find('\n', line + 1);
  }
  WriteText(dir.File("poses.csv"), csv);
}

TEST(ReplayVehicle, ReplaysBrightonBeachFramesInTimeOrderWithTheirGps) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  const std::string dir = kAerialDir + "/brighton_beach";
  auto vehicle = ReplayVehicle::Open(dir);
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  ASSERT_EQ(vehicle->frame_count(), 18u);
  EXPECT_FALSE(vehicle->current_frame());
  EXPECT_DOUBLE_EQ(vehicle->FrameTime(0), 0.0);
  // The ENU origin is the first frame's GPS position.
  EXPECT_DOUBLE_EQ(vehicle->frame().origin().lat_deg, 46.842607083);
  EXPECT_DOUBLE_EQ(vehicle->frame().origin().lon_deg, -91.994559889);

  MissionTime previous_t = -1;
  std::size_t released = 0;
  while (const auto next = vehicle->NextFrameTime()) {
    EXPECT_GT(*next, previous_t);
    previous_t = *next;
    vehicle->AdvanceTo(*next);
    ASSERT_TRUE(vehicle->current_frame());
    EXPECT_EQ(*vehicle->current_frame(), released);
    const Telemetry telemetry = vehicle->GetTelemetry();
    EXPECT_DOUBLE_EQ(telemetry.t, *next);
    ASSERT_TRUE(telemetry.sensors.gps);
    const RecordedFrame& recorded = vehicle->flight().frames[released];
    EXPECT_DOUBLE_EQ(telemetry.sensors.gps->position.lat_deg, recorded.position.lat_deg);
    EXPECT_DOUBLE_EQ(telemetry.sensors.gps->position.lon_deg, recorded.position.lon_deg);
    ++released;
  }
  EXPECT_EQ(released, 18u);

  // The last frame, DJI_0035.jpg: 46.842716556,-91.993455306 in poses.csv.
  EXPECT_EQ(vehicle->flight().frames.back().filename, "DJI_0035.jpg");
  ASSERT_TRUE(vehicle->GetTelemetry().sensors.gps);
  EXPECT_DOUBLE_EQ(vehicle->GetTelemetry().sensors.gps->position.lat_deg, 46.842716556);
  EXPECT_DOUBLE_EQ(vehicle->GetTelemetry().sensors.gps->position.lon_deg, -91.993455306);
  // Sixth row, DJI_0023.jpg: 46.843038056,-91.993923056, 35 s after the first.
  const RecordedFrame& sixth = vehicle->flight().frames[5];
  EXPECT_EQ(sixth.filename, "DJI_0023.jpg");
  EXPECT_DOUBLE_EQ(sixth.position.lat_deg, 46.843038056);
  EXPECT_DOUBLE_EQ(sixth.position.lon_deg, -91.993923056);
  EXPECT_DOUBLE_EQ(vehicle->FrameTime(5), 35.0);
  const auto capture = vehicle->Capture(CameraId::kNavigation);
  ASSERT_TRUE(capture) << capture.error().message;
  EXPECT_EQ(capture->image.width, 1000);
  EXPECT_EQ(capture->image.height, 562);
  EXPECT_EQ(capture->image.channels, 3);
  EXPECT_EQ(capture->image.pixels.size(), 1000u * 562u * 3u);
  EXPECT_EQ(capture->metadata.frame_name, vehicle->flight().frames.back().filename);
  EXPECT_DOUBLE_EQ(capture->metadata.t, vehicle->FrameTime(17));
  ASSERT_TRUE(capture->metadata.gps_position);
  EXPECT_DOUBLE_EQ(capture->metadata.gps_position->lat_deg,
                   vehicle->flight().frames.back().position.lat_deg);
  ASSERT_TRUE(capture->metadata.attitude);
  ASSERT_TRUE(capture->metadata.intrinsics);
  ASSERT_TRUE(capture->metadata.height_agl_m);
}

TEST(ReplayVehicle, ReleasesOnlyFramesAtOrBeforeTheTime) {
  TempDir dir;
  WriteNorthboundFlight(dir, 4);
  auto vehicle = ReplayVehicle::Open(dir.str());
  ASSERT_TRUE(vehicle) << vehicle.error().message;

  const auto early = vehicle->Capture(CameraId::kNavigation);
  ASSERT_FALSE(early);
  EXPECT_NE(early.error().message.find("no frame recorded yet at t=0"), std::string::npos)
      << early.error().message;
  EXPECT_FALSE(vehicle->GetTelemetry().sensors.gps);

  vehicle->AdvanceTo(0.0);
  EXPECT_EQ(vehicle->current_frame(), std::optional<std::size_t>(0));
  vehicle->AdvanceTo(1.999);
  EXPECT_EQ(vehicle->current_frame(), std::optional<std::size_t>(1));
  EXPECT_DOUBLE_EQ(*vehicle->NextFrameTime(), 2.0);
  EXPECT_DOUBLE_EQ(vehicle->GetTelemetry().t, 1.999);
  vehicle->AdvanceTo(100.0);
  EXPECT_EQ(vehicle->current_frame(), std::optional<std::size_t>(3));
  EXPECT_FALSE(vehicle->NextFrameTime());
}

TEST(ReplayVehicle, TelemetryComesFromTheLatestFrame) {
  TempDir dir;
  WriteNorthboundFlight(dir, 3);
  auto vehicle = ReplayVehicle::Open(dir.str());
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  for (const MissionTime t : {0.0, 1.0, 2.0}) {
    vehicle->AdvanceTo(t);
    const Telemetry telemetry = vehicle->GetTelemetry();
    EXPECT_EQ(telemetry.mode, GuidanceMode::kIdle);
    ASSERT_TRUE(telemetry.sensors.gps);
    EXPECT_DOUBLE_EQ(telemetry.sensors.gps->horizontal_sigma_m, 3.0);
    // Finite differences of the recorded positions (central inside, one-sided at the ends).
    EXPECT_NEAR(telemetry.sensors.gps->velocity_enu_mps.y(), 10.0, 0.1) << t;
    EXPECT_NEAR(telemetry.sensors.gps->velocity_enu_mps.x(), 0.0, 1e-3) << t;
    EXPECT_NEAR(telemetry.sensors.gps->velocity_enu_mps.z(), 0.0, 1e-2) << t;
    ASSERT_TRUE(telemetry.sensors.compass_heading_deg);
    EXPECT_DOUBLE_EQ(*telemetry.sensors.compass_heading_deg, 0.0);
    ASSERT_TRUE(telemetry.sensors.laser_height_agl_m);
    EXPECT_DOUBLE_EQ(*telemetry.sensors.laser_height_agl_m, 50.0);
    ASSERT_TRUE(telemetry.sensors.anemometer);
    EXPECT_DOUBLE_EQ(telemetry.sensors.anemometer->airspeed_mps, 9.5);
    EXPECT_FALSE(telemetry.sensors.inclinometer_pitch_deg);  // not in this recording
    EXPECT_FALSE(telemetry.sensors.imu);
  }
  const auto capture = vehicle->Capture(CameraId::kNavigation);
  ASSERT_TRUE(capture) << capture.error().message;
  EXPECT_FALSE(capture->metadata.attitude);  // yaw alone is not an attitude
  EXPECT_FALSE(capture->metadata.intrinsics);
  const Eigen::Matrix3d& r = capture->metadata.rotation_body_from_camera;
  EXPECT_TRUE(r.col(2).isApprox(Eigen::Vector3d(0, 0, -1)));  // optical axis points down
  EXPECT_TRUE(r.col(0).isApprox(Eigen::Vector3d(0, -1, 0)));
  EXPECT_TRUE(r.col(1).isApprox(Eigen::Vector3d(-1, 0, 0)));
}

// Caliterra's IMG_9370 and IMG_9371 share one GPS time stamp (the receiver updates more slowly
// than the camera fires). Each must reach the navigator once, in file order, with its own
// position, and neither may stand in for the other.
TEST(ReplayVehicle, FramesSharingATimeStampAreEachDeliveredOnceInFileOrder) {
  TempDir dir;
  const std::vector<std::string> names = {"a.jpg", "b.jpg", "c.jpg", "d.jpg"};
  WriteFlight(dir,
              "filename,lat,lon,alt,timestamp,yaw,height_agl_m\n"
              "a.jpg,46.0000,7.0,100,2020-01-01T00:00:00Z,0,50\n"
              "b.jpg,46.0001,7.0,100,2020-01-01T00:00:02Z,0,51\n"
              "c.jpg,46.0002,7.0,100,2020-01-01T00:00:02Z,0,52\n"
              "d.jpg,46.0003,7.0,100,2020-01-01T00:00:04Z,0,53\n");
  auto vehicle = ReplayVehicle::Open(dir.str());
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  ASSERT_EQ(vehicle->frame_count(), 4u);
  ASSERT_DOUBLE_EQ(vehicle->FrameTime(1), vehicle->FrameTime(2));

  // The replay loop of `aeroasis replay`: advance to each frame's time, capture once.
  std::vector<std::string> delivered;
  for (std::size_t i = 0; i < vehicle->frame_count(); ++i) {
    vehicle->AdvanceTo(vehicle->FrameTime(i));
    const auto capture = vehicle->Capture(CameraId::kNavigation);
    ASSERT_TRUE(capture) << capture.error().message;
    delivered.push_back(capture->metadata.frame_name);
    EXPECT_DOUBLE_EQ(capture->metadata.t, vehicle->FrameTime(i));
    // Telemetry follows the frame delivered, not the last one released at that time.
    EXPECT_EQ(vehicle->current_frame(), std::optional<std::size_t>(i));
    const Telemetry telemetry = vehicle->GetTelemetry();
    ASSERT_TRUE(telemetry.sensors.gps);
    ASSERT_TRUE(capture->metadata.gps_position);
    EXPECT_DOUBLE_EQ(telemetry.sensors.gps->position.lat_deg,
                     capture->metadata.gps_position->lat_deg);
    ASSERT_TRUE(telemetry.sensors.laser_height_agl_m);
    EXPECT_DOUBLE_EQ(*telemetry.sensors.laser_height_agl_m, 50.0 + static_cast<double>(i));
  }
  EXPECT_EQ(delivered, names);
}

TEST(ReplayVehicle, ACaptureAtASharedTimeStampStartsWithTheFirstFrameAndEndsOnTheLast) {
  TempDir dir;
  WriteFlight(dir,
              "filename,lat,lon,alt,timestamp,yaw\n"
              "a.jpg,46.0000,7.0,100,2020-01-01T00:00:00Z,0\n"
              "b.jpg,46.0001,7.0,100,2020-01-01T00:00:03Z,0\n"
              "c.jpg,46.0002,7.0,100,2020-01-01T00:00:03Z,0\n");
  auto vehicle = ReplayVehicle::Open(dir.str());
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  // Jumping past the first frame: it was never captured, and the capture sees the newest time
  // stamp, starting with its first frame.
  vehicle->AdvanceTo(5.0);
  EXPECT_EQ(vehicle->current_frame(), std::optional<std::size_t>(1));
  std::vector<std::string> delivered;
  for (int k = 0; k < 3; ++k) {
    const auto capture = vehicle->Capture(CameraId::kNavigation);
    ASSERT_TRUE(capture) << capture.error().message;
    delivered.push_back(capture->metadata.frame_name);
  }
  // Once both are delivered, a capture with no time passed returns the last one again.
  EXPECT_EQ(delivered, (std::vector<std::string>{"b.jpg", "c.jpg", "c.jpg"}));
  EXPECT_EQ(vehicle->current_frame(), std::optional<std::size_t>(2));
  EXPECT_FALSE(vehicle->NextFrameTime());
}

// Caliterra's GPS fixes lag its exposures: the replay times frames by the camera and reports the
// fixes interpolated at each exposure.
TEST(ReplayVehicle, FixesTimedApartFromTheExposuresAreInterpolatedAtEachExposure) {
  TempDir dir;
  // Exposures at 0, 2, 4 s; offset (median of 0, 1, -1 s) 0: fixes at 0, 3, 3 s.
  WriteFlight(dir,
              "filename,lat,lon,alt,timestamp,yaw,camera_time_local\n"
              "a.jpg,46.0,7.0,100,2020-01-01T10:00:00Z,,2020:01:01 10:00:00\n"
              "b.jpg,46.3,7.0,130,2020-01-01T10:00:03Z,,2020:01:01 10:00:02\n"
              "c.jpg,46.3,7.0,130,2020-01-01T10:00:03Z,,2020:01:01 10:00:04\n");
  auto vehicle = ReplayVehicle::Open(dir.str());
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  ASSERT_TRUE(vehicle->flight().timed_by_exposure);
  EXPECT_DOUBLE_EQ(vehicle->FrameTime(1), 2.0);
  EXPECT_DOUBLE_EQ(vehicle->FrameTime(2), 4.0);
  EXPECT_DOUBLE_EQ(vehicle->FramePosition(0).lat_deg, 46.0);
  EXPECT_NEAR(vehicle->FramePosition(1).lat_deg, 46.2, 1e-12);  // 2 s of the 3 s between fixes
  EXPECT_NEAR(vehicle->FramePosition(1).alt_m, 120.0, 1e-9);
  EXPECT_DOUBLE_EQ(vehicle->FramePosition(2).lat_deg, 46.3);  // after the last fix: held
  vehicle->AdvanceTo(2.0);
  const auto capture = vehicle->Capture(CameraId::kNavigation);
  ASSERT_TRUE(capture) << capture.error().message;
  EXPECT_EQ(capture->metadata.frame_name, "b.jpg");
  ASSERT_TRUE(capture->metadata.gps_position);
  EXPECT_NEAR(capture->metadata.gps_position->lat_deg, 46.2, 1e-12);
  const Telemetry telemetry = vehicle->GetTelemetry();
  ASSERT_TRUE(telemetry.sensors.gps);
  EXPECT_NEAR(telemetry.sensors.gps->position.lat_deg, 46.2, 1e-12);
}

TEST(ReplayVehicle, RejectsCommandsAndTheScienceCamera) {
  TempDir dir;
  WriteNorthboundFlight(dir, 2);
  auto vehicle = ReplayVehicle::Open(dir.str());
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  const std::string reason = "replay vehicle: a recorded flight cannot be commanded";
  for (const CommandAck& ack :
       {vehicle->GoTo(GoToCommand{}), vehicle->StationKeep(StationKeepCommand{}),
        vehicle->ChangeAltitude(AltitudeCommand{}), vehicle->Hold()}) {
    EXPECT_FALSE(ack.accepted);
    EXPECT_EQ(ack.reason, reason);
  }
  vehicle->AdvanceTo(0);
  const auto science = vehicle->Capture(CameraId::kScience);
  ASSERT_FALSE(science);
  EXPECT_NE(science.error().message.find("recorded flight has no science camera"),
            std::string::npos);
}

TEST(ReplayVehicle, CorruptOrTruncatedJpegGivesACaptureErrorNamingTheFile) {
  TempDir dir;
  WriteNorthboundFlight(dir, 3);
  WriteText(dir.File("f1.jpg"), "this is not a JPEG at all");
  const std::vector<char> whole = ReadBytes(dir.File("f2.jpg"));
  ASSERT_GT(whole.size(), 200u);
  WriteText(dir.File("f2.jpg"), std::string(whole.begin(), whole.begin() + whole.size() * 2 / 3));

  auto vehicle = ReplayVehicle::Open(dir.str());
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  vehicle->AdvanceTo(0);
  EXPECT_TRUE(vehicle->Capture(CameraId::kNavigation));
  vehicle->AdvanceTo(1);
  const auto garbage = vehicle->Capture(CameraId::kNavigation);
  ASSERT_FALSE(garbage);
  EXPECT_NE(garbage.error().message.find(dir.File("f1.jpg")), std::string::npos)
      << garbage.error().message;
  vehicle->AdvanceTo(2);
  const auto truncated = vehicle->Capture(CameraId::kNavigation);
  ASSERT_FALSE(truncated);
  EXPECT_NE(truncated.error().message.find(dir.File("f2.jpg")), std::string::npos)
      << truncated.error().message;
  EXPECT_NE(truncated.error().message.find("truncated"), std::string::npos)
      << truncated.error().message;
}

TEST(ReplayVehicle, GreyJpegStaysOneChannel) {
  TempDir dir;
  WriteJpeg(dir.File("grey.jpg"), CV_8UC1);
  WriteText(dir.File("poses.csv"),
            "filename,lat,lon,alt,timestamp,yaw,pitch_deg,roll_deg\n"
            "grey.jpg,10,20,30,2021-05-05T10:00:00Z,90,1,2\n");
  WriteText(dir.File("camera.yaml"),
            "width_px: 32\nheight_px: 24\nfx_px: 30\nfy_px: 30\ncx_px: 15.5\ncy_px: 11.5\n");
  auto vehicle = ReplayVehicle::Open(dir.str());
  ASSERT_TRUE(vehicle) << vehicle.error().message;
  vehicle->AdvanceTo(0);
  const auto capture = vehicle->Capture(CameraId::kNavigation);
  ASSERT_TRUE(capture) << capture.error().message;
  EXPECT_EQ(capture->image.channels, 1);
  EXPECT_EQ(capture->image.pixels.size(), 32u * 24u);
  ASSERT_TRUE(capture->metadata.attitude);
  EXPECT_DOUBLE_EQ(capture->metadata.attitude->yaw_deg, 90);
  EXPECT_DOUBLE_EQ(capture->metadata.attitude->pitch_deg, 1);
  EXPECT_DOUBLE_EQ(capture->metadata.attitude->roll_deg, 2);
  ASSERT_TRUE(capture->metadata.intrinsics);
  EXPECT_DOUBLE_EQ(capture->metadata.intrinsics->fx_px, 30);
  const Telemetry telemetry = vehicle->GetTelemetry();
  ASSERT_TRUE(telemetry.sensors.gps);
  EXPECT_TRUE(telemetry.sensors.gps->velocity_enu_mps.isZero());  // one frame: no difference
}

TEST(ReplayVehicle, OpenPropagatesTheReadError) {
  TempDir dir;
  const auto vehicle = ReplayVehicle::Open(dir.str());
  ASSERT_FALSE(vehicle);
  EXPECT_NE(vehicle.error().message.find("no images"), std::string::npos)
      << vehicle.error().message;
}

TEST(ReplayVehicle, OpensTheOtherRecordedFlights) {
  for (const char* name : {"seneca_a", "caliterra"}) {
    AEROASIS_REQUIRE_SHARED_DATA(std::string("aerial/") + name);
    const std::string dir = kAerialDir + "/" + name;
    auto vehicle = ReplayVehicle::Open(dir);
    ASSERT_TRUE(vehicle) << vehicle.error().message;
    vehicle->AdvanceTo(vehicle->FrameTime(1));
    const Telemetry telemetry = vehicle->GetTelemetry();
    ASSERT_TRUE(telemetry.sensors.gps) << name;
    EXPECT_TRUE(telemetry.sensors.gps->velocity_enu_mps.allFinite()) << name;
    EXPECT_EQ(telemetry.sensors.compass_heading_deg.has_value(), std::string(name) == "seneca_a");
    EXPECT_EQ(telemetry.sensors.anemometer.has_value(), std::string(name) == "seneca_a");
  }
}

}  // namespace
}  // namespace aeroasis
