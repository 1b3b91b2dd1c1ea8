#pragma once
// The recorded-flight folder format shared by real flights (../shared/data/aerial/*) and simulated
// ones (`aeroasis sim`): images plus poses.csv whose first columns are
//   filename,lat,lon,alt,timestamp,yaw
// followed by optional columns (height_agl_m or rel_alt_m, pitch_deg/roll_deg or
// flight_pitch_deg/flight_roll_deg, groundspeed_mps, airspeed_mps, ...). A simulated flight adds
// camera.yaml (intrinsics) and truth.csv (true state and wind per frame).
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

struct RecordedFrame {
  std::string filename;
  GeoPoint position;       // GPS lat/lon/alt as recorded
  double timestamp_s = 0;  // seconds since the epoch of the recording's clock
  std::optional<double> yaw_deg;
  std::optional<double> height_agl_m;  // altimeter: height above ground (or above take-off)
  std::optional<double> pitch_deg;
  std::optional<double> roll_deg;
  std::optional<double> groundspeed_mps;
  std::optional<double> airspeed_mps;
  int width_px = 0;  // stored image size when the CSV gives it; 0 when unknown
  int height_px = 0;
};

struct RecordedFlight {
  std::string directory;
  std::vector<RecordedFrame> frames;  // sorted by timestamp
  bool timestamps_utc = false;
  std::optional<CameraIntrinsics>
      intrinsics;           // camera.yaml, else EXIF 35 mm-equivalent focal length
  std::string pose_source;  // "poses.csv" or "exif"
};

// Reads a flight folder: poses.csv when present, else the EXIF GPS block of each JPEG. Errors name
// the file, the row/field and what was expected (missing column, NaN, unparsable time, no images).
Result<RecordedFlight> ReadRecordedFlight(const std::string& directory);

// The true state at one recorded frame (simulated flights only).
struct TruthRecord {
  std::string filename;
  double t_s = 0;
  GeoPoint position;
  Eigen::Vector3d position_enu_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_enu_mps = Eigen::Vector3d::Zero();
  Attitude attitude;
  double airspeed_mps = 0;
  double height_agl_m = 0;
  Eigen::Vector3d wind_enu_mps = Eigen::Vector3d::Zero();
  double battery_soc = 0;
};

// Writes a flight folder frame by frame; each image is written before its CSV rows, and rows are
// flushed at once, so a run cut short leaves a readable recording of every frame written so far.
class FlightRecorder {
 public:
  static Result<FlightRecorder> Create(const std::string& directory,
                                       const CameraIntrinsics& intrinsics);
  Status Record(const CapturedImage& image, const RecordedFrame& frame, const TruthRecord& truth);
  const std::string& directory() const { return directory_; }
  int frames_written() const { return frames_written_; }

 private:
  FlightRecorder() = default;
  std::string directory_;
  std::unique_ptr<std::ofstream> poses_;
  std::unique_ptr<std::ofstream> truth_;
  int frames_written_ = 0;
};

}  // namespace aeroasis
