#pragma once
// `aeroasis replay` as a library: the onboard navigation (registration, IBME, the filter, loop
// closures, place recognition, the smoother) over a recorded flight through the ReplayVehicle, as
// the vehicle would have run it, with the products that watch the frames go by (the mosaic, the
// terrain, and the onboard science a caller plugs in), scored against the recorded GPS. Writes
//   OUT/trajectory.csv  filename,t,lat,lon,alt,east_m,north_m,up_m,yaw_deg,status,inliers
//   OUT/summary.json    frames, registrations, timing, the error against the recorded GPS
//   OUT/report.html     the estimated and GPS tracks and the error per frame (self-contained)
//   OUT/events.jsonl    what happened frame by frame (rejections, resets, closures, skips)
//   OUT/mosaic.png, mosaic.json, mosaic.geojson, mosaic.kml, mosaic.tif   the mosaic
//   OUT/terrain.ply, terrain_grid.csv, terrain_elevation.png, terrain.json, dem.tif   terrain
//   OUT/store/, OUT/targets.geojson   the onboard science's products and requests
// Frames that cannot be used (a corrupt JPEG, wrong size) are reported by name and skipped; a
// folder that cannot be read as a flight is refused with the reader's message.
#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/analysis/site_selection.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/visual_navigator.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

struct ReplayOptions {
  std::string flight_dir;   // the recorded flight (poses.csv + images, or EXIF)
  std::string out_dir;      // the run folder (core/run_folder.hpp); never in or over the flight
  bool overwrite = false;   // replace a run folder of an earlier replay
  bool gps_denied = false;  // GPS for the first two frames only (start position and heading)
  bool use_compass = true;  // a recorded yaw that is the GPS course is dropped when GPS is denied
  enum class CameraMount { kAuto, kStabilized, kFixed };
  CameraMount camera_mount =
      CameraMount::kAuto;  // auto: stabilised when poses.csv has gimbal angles

  // The numeric tunables: ranges, units, meanings and what an unset one leaves to the flight in
  // Parameters(), which the command line, Validate() and Describe() read.
  std::optional<double> fx_px;
  std::optional<double> tilt_sigma_deg;
  std::optional<double> compass_sigma_deg;
  std::optional<int> max_frames;
  std::optional<int> leave_out_first;
  std::optional<int> leave_out_last;
  double science_interval_s = 10;

  std::string signatures = "mojave-units";  // the onboard science's set: embedded name or file
  bool mosaic = true;                       // build and write the mosaic
  bool terrain = true;                      // build and write the terrain

  static const ParameterTable<ReplayOptions>& Parameters();
  // Errors name the field and its range.
  Status Validate() const;
  // "name=value ..." of every option, for the log.
  std::string Describe() const;
};

const char* CameraMountName(ReplayOptions::CameraMount mount);

// What the onboard science made of one analysed frame.
struct ScienceFrame {
  int products_stored = 0;
  bool bad_data = false;
  std::vector<ObservationRequest> new_requests;  // sites not requested before
};

// The onboard science replay runs on the frames its cadence picks (the mission's OnboardScience,
// plugged in by the caller: replay does not depend on the mission module).
class ReplayScience {
 public:
  virtual ~ReplayScience() = default;
  // One frame, georeferenced at the navigator's own estimate, taken at flight time t.
  virtual Result<ScienceFrame> Analyse(const CapturedImage& image, MissionTime t) = 0;
};

// Makes the science for a flight once its local frame is known; its products go to `store_dir`.
// Errors: the signature set does not load, the store cannot be made.
using ReplayScienceFactory = std::function<Result<std::unique_ptr<ReplayScience>>(
    const std::string& signatures, const LocalFrame& frame, const std::string& store_dir)>;

struct ReplayHooks {
  ReplayScienceFactory science;  // empty: no onboard science (no store/, no targets.geojson)
  // After each frame (used or skipped): frames done, of total, and a line about it.
  std::function<void(std::size_t done, std::size_t total, const std::string& what)> progress;
};

// One processed frame.
struct ReplayFrame {
  std::size_t index = 0;  // in the recording
  FrameReport report;
  Eigen::Vector3d gps_enu_m = Eigen::Vector3d::Zero();  // the recorded GPS, the reference
  // Thread CPU time each product spent on this frame (the navigator's is report.processing_ms).
  double mosaic_ms = 0;
  double terrain_ms = 0;
  double science_ms = 0;
};

struct ReplayResult {
  std::vector<ReplayFrame> frames;
  std::vector<TrajectoryPoint> trajectory;  // smoothed, one per processed frame
  std::vector<std::string> skipped;         // frames not used, each with why
  nlohmann::json summary;                   // as written to summary.json
  // Thread CPU time of each product's work after the last frame (refinement, files), ms.
  double mosaic_finish_ms = 0;
  double terrain_finish_ms = 0;
  // What could not be made (an empty mosaic, no usable frame): a failed run, reported after
  // everything else was written.
  std::vector<std::string> errors;
};

// Replays a flight and writes its products into options.out_dir. Errors: the flight refused (its
// reader's message), invalid options, an output folder that holds the flight or cannot be
// claimed, no camera intrinsics (naming what each source lacked), the science cannot be made.
Result<ReplayResult> ReplayFlight(const ReplayOptions& options, const ReplayHooks& hooks = {});

}  // namespace aeroasis
