#pragma once
// The recorded-flight folder format shared by real flights (../shared/data/aerial/*) and simulated
// ones (`aeroasis sim`): images plus poses.csv whose first columns are
//   filename,lat,lon,alt,timestamp,yaw
// followed by optional columns (height_agl_m or rel_alt_m, pitch_deg/roll_deg or
// flight_pitch_deg/flight_roll_deg, groundspeed_mps, airspeed_mps, camera_time_local, ...). A
// simulated flight adds camera.yaml (intrinsics) and truth.csv (true state and wind per frame).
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
  // The camera's own clock at the exposure (EXIF DateTimeOriginal + SubSecTimeOriginal, or the
  // poses.csv column camera_time_local in EXIF's "YYYY:MM:DD HH:MM:SS"): a zone-less clock with an
  // unknown offset from timestamp_s. nullopt when not recorded.
  std::optional<double> exposure_time_s;
  std::optional<double> yaw_deg;
  std::optional<double> height_agl_m;  // altimeter: height above ground (or above take-off)
  std::optional<double> pitch_deg;
  std::optional<double> roll_deg;
  std::optional<double> groundspeed_mps;
  std::optional<double> airspeed_mps;
  int width_px = 0;  // stored image size when the CSV gives it; 0 when unknown
  int height_px = 0;
  int original_width_px = 0;  // the camera's width before resizing (poses.csv orig_w); 0: unknown
};

// Where a flight's camera intrinsics come from. They are tried in this order and the first that
// gives a focal length is used; EXIF is read from the first frame.
enum class IntrinsicsSource {
  kCameraYaml,          // camera.yaml in the folder
  kGivenFocalLength,    // a focal length in pixels of the stored images given by the user
  kExif35mmEquivalent,  // EXIF FocalLengthIn35mmFilm (FocalLengthPxFrom35mmEquivalent)
  // EXIF FocalLength with FocalPlaneXResolution and FocalPlaneResolutionUnit, at the camera's
  // width (EXIF PixelXDimension, else poses.csv orig_w, else the stored width) scaled to the
  // stored width.
  kExifFocalPlane,
  // EXIF FocalLength times the crop factor of EXIF Make/Model in lensfun's camera database, or
  // in vehicle/cameras/*.xml for cameras lensfun lacks, as a 35 mm equivalent.
  kCameraCropFactor,
};
const char* IntrinsicsSourceName(IntrinsicsSource source);

struct RecordedFlightOptions {
  // The user's focal length in pixels of the stored images (`replay --fx-px`); second in the
  // order, after camera.yaml.
  std::optional<double> focal_length_px;
};

struct RecordedFlight {
  std::string directory;
  std::vector<RecordedFrame> frames;  // in time order (see timed_by_exposure); ties in file order
  bool timestamps_utc = false;
  // Whether the frames are timed by their exposure clock instead of timestamp_s. That is so when
  // every frame has an exposure time and timestamp_s is not the exposures' time: the two clocks'
  // differences spread over more than their whole-second resolution (Caliterra's time stamps are
  // the GPS fixes', which lag the exposures by 0-3 s and repeat one). Then exposure_offset_s, the
  // median of timestamp_s - exposure_time_s, maps an exposure onto the clock of the positions.
  bool timed_by_exposure = false;
  double exposure_offset_s = 0;
  std::optional<CameraIntrinsics> intrinsics;  // from the first source that has them, if any
  std::optional<IntrinsicsSource> intrinsics_source;
  // With intrinsics: the source and the figures it gave (for the log); without: what each
  // source lacked, so the refusal can name it.
  std::string intrinsics_note;
  std::string pose_source;  // "poses.csv" or "exif"
};

// The focal length in pixels of a W x H image from the EXIF 35 mm-equivalent focal length. CIPA
// defines the equivalent on the diagonal (a 36 x 24 mm frame's, 43.27 mm), so fx = f35 * D / 43.27
// with D the diagonal in pixels of the frame the camera quoted it for: the image itself for
// aspect ratios up to 3:2 (4:3: fx = f35 * W / 34.6; 3:2: f35 * W / 36); for wider ones (16:9)
// the full-width 4:3 frame the image is cut from, as compact and drone cameras do (DJI's FC300S
// quotes 20 mm in both modes).
double FocalLengthPxFrom35mmEquivalent(double focal_length_35mm, int width_px, int height_px);

// Reads a flight folder: poses.csv when present, else the EXIF GPS block of each JPEG. Errors name
// the file, the row/field and what was expected (missing column, NaN, unparsable time, no images).
// The camera intrinsics are resolved in IntrinsicsSource order; a flight none of them covers is
// read without intrinsics (intrinsics_note says what was missing). Malformed camera.yaml is an
// error; a given focal length outside [1, 1e6] px is a bug of the caller (asserted).
Result<RecordedFlight> ReadRecordedFlight(const std::string& directory,
                                          const RecordedFlightOptions& options = {});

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
