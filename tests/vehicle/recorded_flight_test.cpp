#include "aeroasis/vehicle/recorded_flight.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <exiv2/exiv2.hpp>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

const std::string kAerialDir = std::string(AEROASIS_SHARED_DATA_DIR) + "/aerial";

// A fresh folder per test (common/temp_dir.hpp), removed afterwards.
struct TempDir : testing::UniqueTempDir {
  TempDir() : UniqueTempDir("recorded_flight") {}
};

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

void WriteTinyJpeg(const std::string& path, int width = 8, int height = 6) {
  const cv::Mat image(height, width, CV_8UC3, cv::Scalar(40, 120, 200));
  ASSERT_TRUE(cv::imwrite(path, image)) << path;
}

const char* const kHeader = "filename,lat,lon,alt,timestamp,yaw\n";

TEST(RecordedFlight, ReadsBrightonBeachInTimeOrderWithItsGps) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  const std::string dir = kAerialDir + "/brighton_beach";
  const auto flight = ReadRecordedFlight(dir);
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_EQ(flight->frames.size(), 18u);
  EXPECT_EQ(flight->pose_source, "poses.csv");
  EXPECT_FALSE(flight->timestamps_utc);  // DJI DateTimeOriginal has no zone
  for (std::size_t i = 1; i < flight->frames.size(); ++i) {
    EXPECT_GT(flight->frames[i].timestamp_s, flight->frames[i - 1].timestamp_s) << i;
  }
  // First CSV row: DJI_0018.jpg,46.842607083,-91.994559889,198.31,2016-06-23T16:31:59,46,39.8,1.8,3
  const RecordedFrame& first = flight->frames.front();
  EXPECT_EQ(first.filename, "DJI_0018.jpg");
  EXPECT_DOUBLE_EQ(first.position.lat_deg, 46.842607083);
  EXPECT_DOUBLE_EQ(first.position.lon_deg, -91.994559889);
  EXPECT_DOUBLE_EQ(first.position.alt_m, 198.31);
  ASSERT_TRUE(first.yaw_deg && first.height_agl_m && first.pitch_deg && first.roll_deg);
  EXPECT_DOUBLE_EQ(*first.yaw_deg, 46);
  EXPECT_DOUBLE_EQ(*first.height_agl_m, 39.8);  // rel_alt_m stands in for the altimeter
  EXPECT_DOUBLE_EQ(*first.pitch_deg, 1.8);      // flight_pitch_deg
  EXPECT_DOUBLE_EQ(*first.roll_deg, 3);         // flight_roll_deg
  EXPECT_FALSE(first.airspeed_mps);
  EXPECT_EQ(first.width_px, 1000);
  EXPECT_EQ(first.height_px, 562);
  EXPECT_NEAR(flight->frames[1].timestamp_s - first.timestamp_s, 7.0, 1e-9);
  // No camera.yaml: EXIF FocalLengthIn35mmFilm = 20 mm on the diagonal of the FC300S's 4:3 frame
  // (the stored 16:9 image is its full width): 578 px at 1000 px, against the README's nominal
  // 3.61 mm / 6.17 mm * 1000 = 585 px (the 20 mm is rounded from 20.3).
  ASSERT_TRUE(flight->intrinsics);
  EXPECT_EQ(flight->intrinsics->width_px, 1000);
  EXPECT_EQ(flight->intrinsics->height_px, 562);
  EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kExif35mmEquivalent);
  EXPECT_NEAR(flight->intrinsics->fx_px, 577.8, 0.1);
  EXPECT_NEAR(flight->intrinsics->fx_px, 585.0, 0.02 * 585.0);
  EXPECT_DOUBLE_EQ(flight->intrinsics->fy_px, flight->intrinsics->fx_px);
  EXPECT_DOUBLE_EQ(flight->intrinsics->cx_px, 499.5);
  EXPECT_DOUBLE_EQ(flight->intrinsics->cy_px, 280.5);
}

TEST(RecordedFlight, ReadsSenecaWithAutopilotTelemetry) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  const std::string dir = kAerialDir + "/seneca_a";
  const auto flight = ReadRecordedFlight(dir);
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_EQ(flight->frames.size(), 40u);
  EXPECT_TRUE(flight->timestamps_utc);
  const RecordedFrame& first = flight->frames.front();
  EXPECT_EQ(first.filename, "IMG_0474.jpg");
  ASSERT_TRUE(first.height_agl_m && first.pitch_deg && first.roll_deg);
  ASSERT_TRUE(first.groundspeed_mps && first.airspeed_mps);
  EXPECT_DOUBLE_EQ(*first.height_agl_m, 73.42355347);
  EXPECT_DOUBLE_EQ(*first.pitch_deg, 8.758304596);
  EXPECT_DOUBLE_EQ(*first.roll_deg, 0.078608766);
  EXPECT_DOUBLE_EQ(*first.groundspeed_mps, 5.25);
  EXPECT_DOUBLE_EQ(*first.airspeed_mps, 8.310544014);
  // No camera.yaml, no 35 mm equivalent, no focal plane resolution: the crop factor (below).
  EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kCameraCropFactor);
}

TEST(RecordedFlight, ReadsCaliterraWithEmptyYawAndNoAltimeter) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/caliterra");
  const std::string dir = kAerialDir + "/caliterra";
  const auto flight = ReadRecordedFlight(dir);
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_EQ(flight->frames.size(), 36u);
  EXPECT_TRUE(flight->timestamps_utc);
  for (std::size_t i = 0; i < flight->frames.size(); ++i) {
    const RecordedFrame& f = flight->frames[i];
    EXPECT_FALSE(f.yaw_deg) << f.filename;
    EXPECT_FALSE(f.height_agl_m) << f.filename;
    if (i > 0) {
      EXPECT_GE(f.timestamp_s, flight->frames[i - 1].timestamp_s);
    }
  }
  EXPECT_EQ(flight->frames.front().filename, "IMG_9354.jpg");
  // Its time stamps are the GPS fixes' (IMG_9370 and IMG_9371 share one), 0-3 s behind the
  // camera clock that is 5 h behind UTC: the exposures time the frames, 2 s apart as shot.
  EXPECT_TRUE(flight->timed_by_exposure);
  EXPECT_DOUBLE_EQ(flight->exposure_offset_s, 5 * 3600 + 1.0);
  EXPECT_EQ(flight->frames[16].filename, "IMG_9370.jpg");
  EXPECT_EQ(flight->frames[17].filename, "IMG_9371.jpg");
  ASSERT_TRUE(flight->frames[16].exposure_time_s && flight->frames[17].exposure_time_s);
  EXPECT_DOUBLE_EQ(*flight->frames[17].exposure_time_s - *flight->frames[16].exposure_time_s, 2.0);
  EXPECT_DOUBLE_EQ(flight->frames[17].timestamp_s, flight->frames[16].timestamp_s);
}

// Seneca's time stamps are the autopilot's at the trigger: its camera clock (4 h and 34 s off)
// records the same instants, and the flight stays timed by them.
TEST(RecordedFlight, SenecaAndBrightonKeepTheirTimeStamps) {
  for (const char* name : {"seneca_a", "brighton_beach"}) {
    AEROASIS_REQUIRE_SHARED_DATA(std::string("aerial/") + name);
    const auto flight = ReadRecordedFlight(kAerialDir + "/" + name);
    ASSERT_TRUE(flight) << flight.error().message;
    EXPECT_FALSE(flight->timed_by_exposure) << name;
  }
}

TEST(RecordedFlight, GpsFixTimesApartFromTheExposuresTimeTheFramesByTheCamera) {
  TempDir dir;
  for (const char* name : {"a.jpg", "b.jpg", "c.jpg"}) WriteTinyJpeg(dir.File(name));
  // Fixes at 0, 3, 3 s (one repeated); exposures every 2 s on a local clock 2 h behind.
  WriteText(dir.File("poses.csv"),
            "filename,lat,lon,alt,timestamp,yaw,camera_time_local\n"
            "a.jpg,46.0,7.0,100,2020-01-01T10:00:00Z,,2020:01:01 08:00:00\n"
            "b.jpg,46.1,7.0,100,2020-01-01T10:00:03Z,,2020:01:01 08:00:02\n"
            "c.jpg,46.1,7.0,100,2020-01-01T10:00:03Z,,2020:01:01 08:00:04\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_TRUE(flight) << flight.error().message;
  EXPECT_TRUE(flight->timed_by_exposure);
  EXPECT_DOUBLE_EQ(flight->exposure_offset_s, 2 * 3600 + 0.0);  // median of 0, 1, -1 s
  ASSERT_TRUE(flight->frames[2].exposure_time_s);
  EXPECT_DOUBLE_EQ(*flight->frames[2].exposure_time_s - *flight->frames[0].exposure_time_s, 4.0);

  // The same times on one clock: the time stamps stay.
  WriteText(dir.File("poses.csv"),
            "filename,lat,lon,alt,timestamp,yaw,camera_time_local\n"
            "a.jpg,46.0,7.0,100,2020-01-01T10:00:00Z,,2020:01:01 08:00:00\n"
            "b.jpg,46.1,7.0,100,2020-01-01T10:00:03Z,,2020:01:01 08:00:02\n");
  const auto same = ReadRecordedFlight(dir.str());
  ASSERT_TRUE(same) << same.error().message;
  EXPECT_FALSE(same->timed_by_exposure);
}

TEST(RecordedFlight, UnparsableCameraTimeNamesTheLineAndColumn) {
  TempDir dir;
  WriteTinyJpeg(dir.File("a.jpg"));
  WriteText(dir.File("poses.csv"),
            "filename,lat,lon,alt,timestamp,yaw,camera_time_local\n"
            "a.jpg,46.0,7.0,100,2020-01-01T10:00:00Z,,yesterday\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  EXPECT_NE(flight.error().message.find("line 2, column 'camera_time_local'"), std::string::npos)
      << flight.error().message;
}

TEST(RecordedFlight, MissingColumnNamesTheFileAndTheColumn) {
  TempDir dir;
  WriteTinyJpeg(dir.File("a.jpg"));
  WriteText(dir.File("poses.csv"),
            "filename,lon,alt,timestamp,yaw\na.jpg,7.0,100,2020-01-01T00:00:00Z,\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  EXPECT_NE(flight.error().message.find(dir.File("poses.csv")), std::string::npos)
      << flight.error().message;
  EXPECT_NE(flight.error().message.find("missing column 'lat'"), std::string::npos)
      << flight.error().message;
}

TEST(RecordedFlight, NanNamesTheFileLineAndColumn) {
  TempDir dir;
  WriteTinyJpeg(dir.File("a.jpg"));
  WriteTinyJpeg(dir.File("b.jpg"));
  WriteText(dir.File("poses.csv"), std::string(kHeader) +
                                       "a.jpg,46.0,7.0,100,2020-01-01T00:00:00Z,10\n"
                                       "b.jpg,nan,7.0,100,2020-01-01T00:00:01Z,10\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  const std::string& message = flight.error().message;
  EXPECT_NE(message.find(dir.File("poses.csv") + ": line 3, column 'lat'"), std::string::npos)
      << message;
  EXPECT_NE(message.find("expected a latitude in [-90, 90], got 'nan'"), std::string::npos)
      << message;
}

TEST(RecordedFlight, OutOfRangeAndUnparsableNumbersAreRejected) {
  TempDir dir;
  WriteTinyJpeg(dir.File("a.jpg"));
  const auto read_with_row = [&](const std::string& row) {
    WriteText(dir.File("poses.csv"), std::string(kHeader) + row + "\n");
    return ReadRecordedFlight(dir.str());
  };
  const auto far_lon = read_with_row("a.jpg,46.0,187.0,100,2020-01-01T00:00:00Z,");
  ASSERT_FALSE(far_lon);
  EXPECT_NE(far_lon.error().message.find("line 2, column 'lon'"), std::string::npos)
      << far_lon.error().message;
  const auto junk_yaw = read_with_row("a.jpg,46.0,7.0,100,2020-01-01T00:00:00Z,12deg");
  ASSERT_FALSE(junk_yaw);
  EXPECT_NE(junk_yaw.error().message.find("line 2, column 'yaw'"), std::string::npos)
      << junk_yaw.error().message;
  const auto empty_alt = read_with_row("a.jpg,46.0,7.0,,2020-01-01T00:00:00Z,");
  ASSERT_FALSE(empty_alt);
  EXPECT_NE(empty_alt.error().message.find("line 2, column 'alt'"), std::string::npos)
      << empty_alt.error().message;
}

TEST(RecordedFlight, TruncatedRowNamesTheLine) {
  TempDir dir;
  WriteTinyJpeg(dir.File("a.jpg"));
  WriteTinyJpeg(dir.File("b.jpg"));
  WriteText(dir.File("poses.csv"), std::string(kHeader) +
                                       "a.jpg,46.0,7.0,100,2020-01-01T00:00:00Z,10\n"
                                       "b.jpg,46.0001,7.0\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  EXPECT_NE(flight.error().message.find(dir.File("poses.csv") + ": line 3"), std::string::npos)
      << flight.error().message;
  EXPECT_NE(flight.error().message.find("truncated"), std::string::npos) << flight.error().message;
}

TEST(RecordedFlight, UnparsableTimestampNamesTheLine) {
  TempDir dir;
  WriteTinyJpeg(dir.File("a.jpg"));
  WriteText(dir.File("poses.csv"), std::string(kHeader) + "a.jpg,46.0,7.0,100,yesterday,\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  EXPECT_NE(flight.error().message.find("line 2, column 'timestamp'"), std::string::npos)
      << flight.error().message;
}

TEST(RecordedFlight, MixedClocksAreRejected) {
  TempDir dir;
  WriteTinyJpeg(dir.File("a.jpg"));
  WriteTinyJpeg(dir.File("b.jpg"));
  WriteText(dir.File("poses.csv"), std::string(kHeader) +
                                       "a.jpg,46.0,7.0,100,2020-01-01T00:00:00Z,\n"
                                       "b.jpg,46.0,7.0,100,2020-01-01T00:00:01,\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  EXPECT_NE(flight.error().message.find("line 3, column 'timestamp'"), std::string::npos)
      << flight.error().message;
}

TEST(RecordedFlight, ListedImageMustExist) {
  TempDir dir;
  WriteTinyJpeg(dir.File("a.jpg"));
  WriteText(dir.File("poses.csv"), std::string(kHeader) +
                                       "a.jpg,46.0,7.0,100,2020-01-01T00:00:00Z,\n"
                                       "gone.jpg,46.0,7.0,100,2020-01-01T00:00:01Z,\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  EXPECT_NE(flight.error().message.find(dir.File("gone.jpg")), std::string::npos)
      << flight.error().message;
  EXPECT_NE(flight.error().message.find("line 3"), std::string::npos) << flight.error().message;
}

TEST(RecordedFlight, FolderWithoutImagesIsAnError) {
  TempDir dir;
  WriteText(dir.File("notes.txt"), "nothing here\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  EXPECT_EQ(flight.error().message,
            dir.str() + ": no images (expected *.jpg files and optionally poses.csv)");
}

TEST(RecordedFlight, MissingFolderIsAnError) {
  const TempDir parent;
  const std::string dir = parent.File("no_such_flight_folder");
  const auto flight = ReadRecordedFlight(dir);
  ASSERT_FALSE(flight);
  EXPECT_NE(flight.error().message.find(dir), std::string::npos) << flight.error().message;
  EXPECT_NE(flight.error().message.find("does not exist"), std::string::npos);
}

TEST(RecordedFlight, SortsByTimeKeepingFileOrderForEqualTimes) {
  TempDir dir;
  for (const char* name : {"a.jpg", "b.jpg", "c.jpg", "d.jpg"}) WriteTinyJpeg(dir.File(name));
  // Columns in another order, CRLF line ends, quoted cells and optional columns with gaps.
  WriteText(dir.File("poses.csv"),
            "timestamp,filename,yaw,lat,lon,alt,height_agl_m,rel_alt_m,w,h\r\n"
            "2020-01-01T00:00:05Z,a.jpg,,46.0,7.0,100,50,1,8,6\r\n"
            "2020-01-01T00:00:02Z,\"b.jpg\",90,46.1,7.1,101,,2,8,6\r\n"
            "2020-01-01T00:00:05Z,c.jpg,180,46.2,7.2,102,52,3,,\r\n"
            "2020-01-01T00:00:01Z,d.jpg,270,46.3,7.3,103,53,4,8,6\r\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_EQ(flight->frames.size(), 4u);
  EXPECT_EQ(flight->frames[0].filename, "d.jpg");
  EXPECT_EQ(flight->frames[1].filename, "b.jpg");
  EXPECT_EQ(flight->frames[2].filename, "a.jpg");
  EXPECT_EQ(flight->frames[3].filename, "c.jpg");
  EXPECT_FALSE(flight->frames[2].yaw_deg);
  // height_agl_m wins over rel_alt_m for the whole file, so an empty cell stays empty.
  EXPECT_FALSE(flight->frames[1].height_agl_m);
  EXPECT_DOUBLE_EQ(*flight->frames[2].height_agl_m, 50);
  EXPECT_EQ(flight->frames[3].width_px, 0);
  EXPECT_EQ(flight->frames[0].width_px, 8);
  EXPECT_DOUBLE_EQ(flight->frames[0].position.lat_deg, 46.3);
  EXPECT_TRUE(flight->timestamps_utc);
}

TEST(RecordedFlight, BadCameraYamlNamesTheFileAndKey) {
  TempDir dir;
  WriteTinyJpeg(dir.File("a.jpg"));
  WriteText(dir.File("poses.csv"),
            std::string(kHeader) + "a.jpg,46.0,7.0,100,2020-01-01T00:00:00Z,\n");
  WriteText(dir.File("camera.yaml"),
            "width_px: 8\nheight_px: 6\nfx_px: -5\nfy_px: 5\ncx_px: 3.5\ncy_px: 2.5\n");
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  EXPECT_NE(flight.error().message.find(dir.File("camera.yaml") + ": fx_px"), std::string::npos)
      << flight.error().message;

  WriteText(dir.File("camera.yaml"), "width_px: 8\nheight_px: 6\nfx_px: 5\nfy_px: 5\ncx_px: 3.5\n");
  const auto missing = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("missing key 'cy_px'"), std::string::npos)
      << missing.error().message;
}

TEST(FlightRecorder, RoundTripReproducesPositionsTimesAndIntrinsics) {
  TempDir dir;
  const std::string flight_dir = dir.File("sim_flight");  // Create makes the folder
  CameraIntrinsics k;
  k.width_px = 32;
  k.height_px = 24;
  k.fx_px = 30.25;
  k.fy_px = 30.5;
  k.cx_px = 15.5;
  k.cy_px = 11.5;
  auto recorder = FlightRecorder::Create(flight_dir, k);
  ASSERT_TRUE(recorder) << recorder.error().message;

  const double t0_s = 1'700'000'000.0;
  for (int i = 0; i < 3; ++i) {
    CapturedImage image;
    image.image.width = 32;
    image.image.height = 24;
    image.image.channels = i == 1 ? 1 : 3;
    image.image.pixels.assign(32 * 24 * image.image.channels, static_cast<std::uint8_t>(60 * i));
    RecordedFrame frame;
    frame.filename = "frame_" + std::to_string(i) + ".jpg";
    frame.position = GeoPoint{46.123456789 + 1e-4 * i, -91.987654321 - 2e-4 * i, 250.125 + i};
    frame.timestamp_s = t0_s + 0.5 * i;
    frame.yaw_deg = 10.0 * i;
    frame.height_agl_m = 40.0 + i;
    frame.pitch_deg = 1.5;
    frame.roll_deg = -2.25;
    if (i != 2) frame.airspeed_mps = 8.5;
    TruthRecord truth;
    truth.filename = frame.filename;
    truth.t_s = 0.5 * i;
    truth.position = frame.position;
    const auto status = recorder->Record(image, frame, truth);
    ASSERT_TRUE(status) << status.error().message;
  }
  EXPECT_EQ(recorder->frames_written(), 3);

  const auto flight = ReadRecordedFlight(flight_dir);
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_EQ(flight->frames.size(), 3u);
  EXPECT_TRUE(flight->timestamps_utc);
  for (int i = 0; i < 3; ++i) {
    const RecordedFrame& f = flight->frames[static_cast<std::size_t>(i)];
    EXPECT_EQ(f.filename, "frame_" + std::to_string(i) + ".jpg");
    EXPECT_NEAR(f.position.lat_deg, 46.123456789 + 1e-4 * i, 1e-9);
    EXPECT_NEAR(f.position.lon_deg, -91.987654321 - 2e-4 * i, 1e-9);
    EXPECT_NEAR(f.position.alt_m, 250.125 + i, 1e-3);
    EXPECT_NEAR(f.timestamp_s, t0_s + 0.5 * i, 1e-3);
    ASSERT_TRUE(f.yaw_deg && f.height_agl_m && f.pitch_deg && f.roll_deg);
    EXPECT_NEAR(*f.yaw_deg, 10.0 * i, 1e-6);
    EXPECT_NEAR(*f.height_agl_m, 40.0 + i, 1e-3);
    EXPECT_EQ(f.airspeed_mps.has_value(), i != 2);
    EXPECT_FALSE(f.groundspeed_mps);
    EXPECT_EQ(f.width_px, 32);
    EXPECT_EQ(f.height_px, 24);
    const cv::Mat decoded = cv::imread(dir.File("sim_flight/" + f.filename), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(decoded.empty()) << f.filename;
    EXPECT_EQ(decoded.channels(), i == 1 ? 1 : 3);
  }
  ASSERT_TRUE(flight->intrinsics);
  EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kCameraYaml);
  EXPECT_EQ(flight->intrinsics->width_px, k.width_px);
  EXPECT_EQ(flight->intrinsics->height_px, k.height_px);
  EXPECT_DOUBLE_EQ(flight->intrinsics->fx_px, k.fx_px);
  EXPECT_DOUBLE_EQ(flight->intrinsics->fy_px, k.fy_px);
  EXPECT_DOUBLE_EQ(flight->intrinsics->cx_px, k.cx_px);
  EXPECT_DOUBLE_EQ(flight->intrinsics->cy_px, k.cy_px);

  std::ifstream truth(dir.File("sim_flight/truth.csv"));
  std::string line;
  int lines = 0;
  while (std::getline(truth, line)) ++lines;
  EXPECT_EQ(lines, 4);  // header + one row per frame
  EXPECT_FALSE(fs::exists(dir.File("sim_flight/frame_0.jpg.tmp")));
}

TEST(FlightRecorder, RejectsAnImageWhosePixelsDoNotMatchItsSize) {
  TempDir dir;
  CameraIntrinsics k{8, 6, 10, 10, 3.5, 2.5};
  auto recorder = FlightRecorder::Create(dir.str(), k);
  ASSERT_TRUE(recorder) << recorder.error().message;
  CapturedImage image;
  image.image.width = 8;
  image.image.height = 6;
  image.image.channels = 3;
  image.image.pixels.assign(10, 0);
  RecordedFrame frame;
  frame.filename = "x.jpg";
  frame.position = GeoPoint{1, 2, 3};
  const auto status = recorder->Record(image, frame, TruthRecord{});
  ASSERT_FALSE(status);
  EXPECT_NE(status.error().message.find("x.jpg"), std::string::npos) << status.error().message;
  EXPECT_EQ(recorder->frames_written(), 0);
}

TEST(RecordedFlight, ReadsGpsFromExifWithoutPosesCsv) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  const std::string source = kAerialDir + "/brighton_beach";
  const auto reference = ReadRecordedFlight(source);
  ASSERT_TRUE(reference) << reference.error().message;
  TempDir dir;
  // Copied in reverse name order with the last one renamed, so order must come from the times.
  const std::vector<std::pair<std::string, std::string>> copies = {{"DJI_0020.jpg", "DJI_0020.jpg"},
                                                                   {"DJI_0019.jpg", "DJI_0019.JPG"},
                                                                   {"DJI_0018.jpg", "z.jpeg"}};
  for (const auto& [from, to] : copies) fs::copy_file(source + "/" + from, dir.File(to));
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_TRUE(flight) << flight.error().message;
  EXPECT_EQ(flight->pose_source, "exif");
  ASSERT_EQ(flight->frames.size(), 3u);
  EXPECT_EQ(flight->frames[0].filename, "z.jpeg");
  EXPECT_EQ(flight->frames[1].filename, "DJI_0019.JPG");
  EXPECT_EQ(flight->frames[2].filename, "DJI_0020.jpg");
  for (std::size_t i = 0; i < 3; ++i) {
    const RecordedFrame& exif = flight->frames[i];
    const RecordedFrame& csv = reference->frames[i];
    EXPECT_NEAR(exif.position.lat_deg, csv.position.lat_deg, 1e-6) << csv.filename;
    EXPECT_NEAR(exif.position.lon_deg, csv.position.lon_deg, 1e-6) << csv.filename;
    EXPECT_NEAR(exif.position.alt_m, csv.position.alt_m, 0.01) << csv.filename;
    EXPECT_NEAR(exif.timestamp_s, csv.timestamp_s, 1e-6) << csv.filename;
    EXPECT_EQ(exif.width_px, 1000);
    EXPECT_EQ(exif.height_px, 562);
  }
  ASSERT_TRUE(flight->intrinsics);
  EXPECT_DOUBLE_EQ(flight->intrinsics->fx_px, reference->intrinsics->fx_px);
}

// The 35 mm equivalent is defined on the 43.27 mm diagonal of the 36 x 24 mm frame.
TEST(RecordedFlight, FocalLengthFrom35mmEquivalentUsesTheDiagonal) {
  // 3:2 (the 35 mm frame's own shape): the width scales as 36 mm.
  EXPECT_NEAR(FocalLengthPxFrom35mmEquivalent(36.0, 3000, 2000), 3000.0, 1e-9);
  // 4:3: the same diagonal spans a 34.6 mm wide frame.
  EXPECT_NEAR(FocalLengthPxFrom35mmEquivalent(24.0, 4000, 3000),
              24.0 * 4000.0 / (0.8 * std::hypot(36.0, 24.0)), 1e-9);
  EXPECT_NEAR(FocalLengthPxFrom35mmEquivalent(24.0, 4000, 3000), 24.0 * 4000.0 / 34.61, 0.5);
  // Portrait is the same camera turned.
  EXPECT_DOUBLE_EQ(FocalLengthPxFrom35mmEquivalent(24.0, 3000, 4000),
                   FocalLengthPxFrom35mmEquivalent(24.0, 4000, 3000));
  // 16:9 cut from a 4:3 frame's full width: the 4:3 frame's diagonal, not the crop's.
  EXPECT_DOUBLE_EQ(FocalLengthPxFrom35mmEquivalent(20.0, 1000, 562),
                   FocalLengthPxFrom35mmEquivalent(20.0, 1000, 750));
  // Square: its own diagonal.
  EXPECT_NEAR(FocalLengthPxFrom35mmEquivalent(43.0, 1000, 1000),
              43.0 * std::hypot(1000.0, 1000.0) / std::hypot(36.0, 24.0), 1e-9);
}

TEST(RecordedFlight, JpegWithoutGpsAndWithoutCsvRowNamesTheFile) {
  TempDir dir;
  WriteTinyJpeg(dir.File("no_gps.jpg"));
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_FALSE(flight);
  EXPECT_NE(flight.error().message.find(dir.File("no_gps.jpg")), std::string::npos)
      << flight.error().message;
  EXPECT_NE(flight.error().message.find("GPS"), std::string::npos) << flight.error().message;
}

// --- Camera intrinsics, in IntrinsicsSource order ----------------------------------------------

// The focal lengths each flight's README gives at the stored 1000 px width (fx/W from the lens's
// focal length and the sensor's width), which EXIF must reproduce within 2 %.
TEST(RecordedFlightIntrinsics, EachFlightsExifFocalLengthIsWithinTwoPercentOfItsReadme) {
  struct Case {
    const char* folder;
    IntrinsicsSource source;
    double readme_fx_px;
  };
  for (const Case& c : {Case{"seneca_a", IntrinsicsSource::kCameraCropFactor, 694},
                        Case{"seneca_c", IntrinsicsSource::kCameraCropFactor, 694},
                        Case{"caliterra", IntrinsicsSource::kCameraCropFactor, 726},
                        Case{"brighton_beach", IntrinsicsSource::kExif35mmEquivalent, 585}}) {
    AEROASIS_REQUIRE_SHARED_DATA(std::string("aerial/") + c.folder);
    const std::string dir = kAerialDir + "/" + c.folder;
    ASSERT_FALSE(fs::exists(dir + "/camera.yaml")) << dir;
    const auto flight = ReadRecordedFlight(dir);
    ASSERT_TRUE(flight) << flight.error().message;
    ASSERT_TRUE(flight->intrinsics) << c.folder << ": " << flight->intrinsics_note;
    EXPECT_EQ(flight->intrinsics_source, c.source) << c.folder;
    EXPECT_EQ(flight->intrinsics->width_px, 1000) << c.folder;
    EXPECT_NEAR(flight->intrinsics->fx_px, c.readme_fx_px, 0.02 * c.readme_fx_px)
        << c.folder << ": " << flight->intrinsics_note;
  }
}

// Seneca's untouched originals are 3600 px wide, but their EXIF (PixelXDimension 4000,
// FocalPlaneXResolution 4000 px per 0.244 in) is the camera's 4000 px frame: scaled from there,
// 4.3 mm gives the README's 694 px at 1000 px (from the 3600 px it would be 771 px).
TEST(RecordedFlightIntrinsics, FocalPlaneResolutionOfSenecasOriginalsIsScaledFromTheCamerasWidth) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a/fullres");
  const auto flight = ReadRecordedFlight(kAerialDir + "/seneca_a/fullres");
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_TRUE(flight->intrinsics) << flight->intrinsics_note;
  EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kExifFocalPlane);
  EXPECT_EQ(flight->intrinsics->width_px, 3600);
  EXPECT_NEAR(flight->intrinsics->fx_px * 1000 / 3600, 694, 0.02 * 694) << flight->intrinsics_note;
  EXPECT_NE(flight->intrinsics_note.find("EXIF PixelXDimension"), std::string::npos)
      << flight->intrinsics_note;
}

// EXIF tags of a test image, written with exiv2 as a camera would.
struct CameraTags {
  std::string make;
  std::string model;
  std::string focal_length;       // rational, e.g. "43/10"
  std::string focal_length_35mm;  // short
  std::string focal_plane_x_resolution;
  std::string focal_plane_unit;  // short
  std::string pixel_x_dimension;
};

void WriteJpegWithTags(const std::string& path, const CameraTags& tags, int width = 100,
                       int height = 75) {
  WriteTinyJpeg(path, width, height);
  auto image = Exiv2::ImageFactory::open(path);
  ASSERT_TRUE(image.get() != nullptr);
  image->readMetadata();
  Exiv2::ExifData& exif = image->exifData();
  if (!tags.make.empty()) exif["Exif.Image.Make"] = tags.make;
  if (!tags.model.empty()) exif["Exif.Image.Model"] = tags.model;
  const auto rational = [&](const char* key, const std::string& value) {
    if (value.empty()) return;
    Exiv2::URationalValue v;
    v.read(value);
    exif[key] = v;
  };
  const auto number = [&](const char* key, const std::string& value) {
    if (value.empty()) return;
    Exiv2::UShortValue v;
    v.read(value);
    exif[key] = v;
  };
  rational("Exif.Photo.FocalLength", tags.focal_length);
  number("Exif.Photo.FocalLengthIn35mmFilm", tags.focal_length_35mm);
  rational("Exif.Photo.FocalPlaneXResolution", tags.focal_plane_x_resolution);
  number("Exif.Photo.FocalPlaneResolutionUnit", tags.focal_plane_unit);
  number("Exif.Photo.PixelXDimension", tags.pixel_x_dimension);
  image->writeMetadata();
}

// One frame, with a poses.csv that gives its stored size and, when not 0, the original width.
void WriteOneFrameFlight(const TempDir& dir, const CameraTags& tags, int original_width = 0) {
  WriteJpegWithTags(dir.File("a.jpg"), tags);
  WriteText(dir.File("poses.csv"), std::string("filename,lat,lon,alt,timestamp,yaw,orig_w,w,h\n") +
                                       "a.jpg,46.1,-91.9,250,2020-01-01T00:00:00Z,0," +
                                       (original_width > 0 ? std::to_string(original_width) : "") +
                                       ",100,75\n");
}

// Tags for every EXIF source at once, each giving a different focal length.
CameraTags EveryExifSource() {
  return {"Canon", "Canon PowerShot SX260 HS", "45/10", "50", "16393/1", "2", "4000"};
}

TEST(RecordedFlightIntrinsics, CameraYamlComesBeforeAGivenFocalLengthAndEveryExifSource) {
  TempDir dir;
  WriteOneFrameFlight(dir, EveryExifSource());
  WriteText(dir.File("camera.yaml"),
            "width_px: 100\nheight_px: 75\nfx_px: 123\nfy_px: 124\ncx_px: 49.5\ncy_px: 37\n");
  const auto flight = ReadRecordedFlight(dir.str(), RecordedFlightOptions{88.0});
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_TRUE(flight->intrinsics);
  EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kCameraYaml);
  EXPECT_DOUBLE_EQ(flight->intrinsics->fx_px, 123);
  EXPECT_DOUBLE_EQ(flight->intrinsics->fy_px, 124);
}

TEST(RecordedFlightIntrinsics, AGivenFocalLengthComesBeforeEveryExifSource) {
  TempDir dir;
  WriteOneFrameFlight(dir, EveryExifSource());
  const auto flight = ReadRecordedFlight(dir.str(), RecordedFlightOptions{88.0});
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_TRUE(flight->intrinsics);
  EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kGivenFocalLength);
  EXPECT_DOUBLE_EQ(flight->intrinsics->fx_px, 88);
  EXPECT_DOUBLE_EQ(flight->intrinsics->fy_px, 88);
  EXPECT_DOUBLE_EQ(flight->intrinsics->cx_px, 49.5);
  EXPECT_DOUBLE_EQ(flight->intrinsics->cy_px, 37);
}

TEST(RecordedFlightIntrinsics, TheSizeForAGivenFocalLengthComesFromTheImageWithoutPosesCsvSizes) {
  TempDir dir;
  WriteJpegWithTags(dir.File("a.jpg"), {}, 64, 48);
  WriteText(dir.File("poses.csv"),
            std::string(kHeader) + "a.jpg,46.1,-91.9,250,2020-01-01T00:00:00Z,0\n");
  const auto flight = ReadRecordedFlight(dir.str(), RecordedFlightOptions{50.0});
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_TRUE(flight->intrinsics) << flight->intrinsics_note;
  EXPECT_EQ(flight->intrinsics->width_px, 64);
  EXPECT_EQ(flight->intrinsics->height_px, 48);
}

TEST(RecordedFlightIntrinsics, The35mmEquivalentComesBeforeTheFocalPlaneAndTheCropFactor) {
  TempDir dir;
  WriteOneFrameFlight(dir, EveryExifSource());
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_TRUE(flight->intrinsics);
  EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kExif35mmEquivalent);
  // 50 mm on the 43.27 mm diagonal of a 100 x 75 frame (125 px).
  EXPECT_NEAR(flight->intrinsics->fx_px, 50 * 125 / std::hypot(36, 24), 1e-9);
}

TEST(RecordedFlightIntrinsics, TheFocalPlaneResolutionComesBeforeTheCropFactor) {
  TempDir dir;
  CameraTags tags = EveryExifSource();
  tags.focal_length_35mm.clear();
  WriteOneFrameFlight(dir, tags);
  const auto flight = ReadRecordedFlight(dir.str());
  ASSERT_TRUE(flight) << flight.error().message;
  ASSERT_TRUE(flight->intrinsics);
  EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kExifFocalPlane);
  // 4.5 mm x 16393 px/inch at the camera's 4000 px (PixelXDimension), at the stored 100 px.
  EXPECT_NEAR(flight->intrinsics->fx_px, 4.5 * 16393 / 25.4 * 100 / 4000, 1e-9);
  EXPECT_NE(flight->intrinsics_note.find("PixelXDimension"), std::string::npos);
}

// Without PixelXDimension, the camera's width is poses.csv's orig_w; without either, the stored
// image is taken as the camera's frame; a centimetre unit is read as one.
TEST(RecordedFlightIntrinsics, TheFocalPlaneResolutionIsAtTheOriginalWidthElseTheStoredOne) {
  struct Case {
    std::string unit;
    double per_unit;
    int original_width;
    double expected_fx_px;
  };
  for (const Case& c : {Case{"2", 16393, 3600, 4.3 * 16393 / 25.4 * 100 / 3600},
                        Case{"3", 6454, 0, 4.3 * 6454 / 10}}) {
    TempDir dir;
    WriteOneFrameFlight(dir,
                        {"Canon", "Canon PowerShot SX260 HS", "43/10", "",
                         std::to_string(static_cast<int>(c.per_unit)) + "/1", c.unit, ""},
                        c.original_width);
    const auto flight = ReadRecordedFlight(dir.str());
    ASSERT_TRUE(flight) << flight.error().message;
    ASSERT_TRUE(flight->intrinsics) << flight->intrinsics_note;
    EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kExifFocalPlane) << c.unit;
    EXPECT_NEAR(flight->intrinsics->fx_px, c.expected_fx_px, 1e-9) << flight->intrinsics_note;
    EXPECT_NE(flight->intrinsics_note.find(c.original_width > 0 ? "orig_w" : "the stored width"),
              std::string::npos)
        << flight->intrinsics_note;
  }
}

// The crop factor comes from lensfun's database (the SX260 HS, 5.56) or, for a camera it lacks,
// from vehicle/cameras/ (the ELPH 300 HS, lensfun's IXUS 220 HS, 5.58).
TEST(RecordedFlightIntrinsics, TheCropFactorComesFromLensfunElseFromOurCameraAdditions) {
  struct Case {
    const char* model;
    double crop_factor;
    const char* database;
  };
  for (const Case& c :
       {Case{"Canon PowerShot SX260 HS", 5.56, "(lensfun)"},
        Case{"Canon PowerShot ELPH 300 HS", 5.58, "(vehicle/cameras/lensfun_additions.xml)"}}) {
    TempDir dir;
    WriteOneFrameFlight(dir, {"Canon", c.model, "43/10", "", "", "", ""});
    const auto flight = ReadRecordedFlight(dir.str());
    ASSERT_TRUE(flight) << flight.error().message;
    ASSERT_TRUE(flight->intrinsics) << flight->intrinsics_note;
    EXPECT_EQ(flight->intrinsics_source, IntrinsicsSource::kCameraCropFactor) << c.model;
    EXPECT_NEAR(flight->intrinsics->fx_px, 4.3 * c.crop_factor * 125 / std::hypot(36, 24), 1e-3)
        << flight->intrinsics_note;
    EXPECT_NE(flight->intrinsics_note.find(c.database), std::string::npos)
        << flight->intrinsics_note;
  }
}

TEST(RecordedFlightIntrinsics, WithNoSourceTheNoteNamesWhatEachSourceLacked) {
  {
    TempDir dir;
    WriteOneFrameFlight(dir, {"Nobody", "Camera 1", "43/10", "", "", "", ""});
    const auto flight = ReadRecordedFlight(dir.str());
    ASSERT_TRUE(flight) << flight.error().message;
    EXPECT_FALSE(flight->intrinsics);
    EXPECT_FALSE(flight->intrinsics_source);
    for (const char* missing : {"a.jpg: no camera.yaml", "no focal length given",
                                "no EXIF FocalLengthIn35mmFilm", "no EXIF FocalPlaneXResolution",
                                "camera 'Nobody' 'Camera 1' is in none of: lensfun's database, "
                                "vehicle/cameras/lensfun_additions.xml"}) {
      EXPECT_NE(flight->intrinsics_note.find(missing), std::string::npos)
          << missing << " in: " << flight->intrinsics_note;
    }
  }
  {
    TempDir dir;
    WriteOneFrameFlight(dir, {});
    const auto flight = ReadRecordedFlight(dir.str());
    ASSERT_TRUE(flight) << flight.error().message;
    EXPECT_FALSE(flight->intrinsics);
    EXPECT_NE(flight->intrinsics_note.find("no EXIF FocalLength"), std::string::npos)
        << flight->intrinsics_note;
  }
}

// A focal plane resolution that makes no sense (fx below a pixel, a unit that is no length) is
// said and passed over for the next source.
TEST(RecordedFlightIntrinsics, AnImplausibleFocalPlaneResolutionIsPassedOverAndSaid) {
  for (const auto& [resolution, unit, why] :
       {std::tuple<std::string, std::string, std::string>{"1/1000000", "2", "outside [1, 1e6]"},
        {"16393/1", "1", "FocalPlaneResolutionUnit 1 is not a length"}}) {
    TempDir dir;
    WriteOneFrameFlight(dir, {"Nobody", "Camera 1", "43/10", "", resolution, unit, ""});
    const auto flight = ReadRecordedFlight(dir.str());
    ASSERT_TRUE(flight) << flight.error().message;
    EXPECT_FALSE(flight->intrinsics);
    EXPECT_NE(flight->intrinsics_note.find(why), std::string::npos) << flight->intrinsics_note;
  }
}

}  // namespace
}  // namespace aeroasis
