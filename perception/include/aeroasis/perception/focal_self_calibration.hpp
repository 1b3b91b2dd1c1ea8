#pragma once
// The last resort of a recorded flight's intrinsics (after vehicle/recorded_flight.hpp's
// IntrinsicsSource order, every EXIF source included): the focal length in pixels from the image
// motion of the first frames against their GPS baselines and altimeter heights. A camera looking
// down from height h over level ground sees a ground step b as an image shift of fx * b / h
// pixels, so each registered consecutive pair gives fx = shift * h / b (the shift of the image
// centre through the pair's homography; h the mean of the two heights above ground). The median
// over the pairs is the estimate; it is refused when too few pairs register or they disagree.
//
// It measures the focal length in the altimeter's units, as the navigation uses it (h / fx is
// what turns an image shift into metres): trees above the take-off point, or an altimeter's bias,
// land in it as they land in the navigator's IBME scale.
#include <string>
#include <string_view>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/image_registration.hpp"
#include "aeroasis/vehicle/replay_vehicle.hpp"

namespace aeroasis {

struct FocalSelfCalibrationOptions {
  int max_frames = 12;        // the first frames used
  int min_pairs = 4;          // registered pairs needed
  double min_baseline_m = 8;  // shorter GPS steps are skipped (GPS noise is 1-3 m)
  double min_height_m = 5;    // lower heights above ground are skipped, metres
  double max_spread = 0.15;   // (p75 - p25) / median of the estimates at most this
  RegistrationOptions registration;

  static const ParameterTable<FocalSelfCalibrationOptions>& Parameters();
  Status Validate(std::string_view source = "focal_self_calibration") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

struct FocalSelfCalibration {
  CameraIntrinsics intrinsics;  // the focal length at the stored size (CameraIntrinsics::Centred)
  int pairs = 0;                // estimates the median is over
  double spread = 0;            // (p75 - p25) / median
  std::string note;             // how it was made, for the log
};

// Reads the flight's first frames from its folder (the vehicle is not advanced). Errors say what
// is missing (no height above ground, too few registered pairs, estimates that disagree), naming
// the flight.
Result<FocalSelfCalibration> SelfCalibrateFocalLength(const ReplayVehicle& vehicle,
                                                      const FocalSelfCalibrationOptions& options);

}  // namespace aeroasis
