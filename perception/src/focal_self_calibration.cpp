#include "aeroasis/perception/focal_self_calibration.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <vector>

#include "aeroasis/core/statistics.hpp"
#include "aeroasis/vehicle/image_io.hpp"

namespace aeroasis {

const ParameterTable<FocalSelfCalibrationOptions>& FocalSelfCalibrationOptions::Parameters() {
  static const ParameterTable<FocalSelfCalibrationOptions> table({
      {"max_frames", &FocalSelfCalibrationOptions::max_frames, ParameterRange::Closed(2, 1000), "",
       "the first frames used"},
      {"min_pairs", &FocalSelfCalibrationOptions::min_pairs, ParameterRange::Closed(1, 1000), "",
       "registered pairs needed"},
      {"min_baseline_m", &FocalSelfCalibrationOptions::min_baseline_m,
       ParameterRange::Closed(0.1, 1e4), "m", "shorter GPS steps are skipped (GPS noise is 1-3 m)"},
      {"min_height_m", &FocalSelfCalibrationOptions::min_height_m, ParameterRange::Closed(0.1, 1e5),
       "m", "lower heights above ground are skipped"},
      {"max_spread", &FocalSelfCalibrationOptions::max_spread, ParameterRange::Closed(0, 10), "",
       "(p75 - p25) / median of the estimates at most this"},
  });
  return table;
}

Status FocalSelfCalibrationOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  return registration.Validate();
}

Result<FocalSelfCalibration> SelfCalibrateFocalLength(const ReplayVehicle& vehicle,
                                                      const FocalSelfCalibrationOptions& options) {
  if (auto valid = options.Validate(); !valid) return tl::unexpected(valid.error());
  const RecordedFlight& flight = vehicle.flight();
  const std::size_t n = std::min<std::size_t>(vehicle.frame_count(), options.max_frames);
  const auto fail = [&](const std::string& why) {
    return Fail(fmt::format("{}: no focal self-calibration from the first {} frames: {}",
                            flight.directory, n, why));
  };
  std::vector<double> estimates;
  int short_steps = 0;
  int not_registered = 0;
  int without_height = 0;
  FocalSelfCalibration c;
  int width = 0;
  int height = 0;
  std::optional<Image> previous;
  for (std::size_t i = 0; i < n; ++i) {
    const RecordedFrame& frame = flight.frames[i];
    auto image = ReadImageFile((std::filesystem::path(flight.directory) / frame.filename).string());
    if (!image) {
      previous.reset();  // a corrupt frame breaks the pair on either side
      continue;
    }
    if (width == 0) {
      width = image->width;
      height = image->height;
    }
    if (previous && image->width == width && image->height == height) {
      const RecordedFrame& before = flight.frames[i - 1];
      const double step_m = (vehicle.frame().ToEnu(vehicle.FramePosition(i)) -
                             vehicle.frame().ToEnu(vehicle.FramePosition(i - 1)))
                                .head<2>()
                                .norm();
      const double height_m = before.height_agl_m && frame.height_agl_m
                                  ? 0.5 * (*before.height_agl_m + *frame.height_agl_m)
                                  : 0.0;
      if (!before.height_agl_m || !frame.height_agl_m || height_m < options.min_height_m) {
        ++without_height;
      } else if (step_m < options.min_baseline_m) {
        ++short_steps;
      } else {
        auto registration = RegisterImages(*previous, *image, options.registration);
        if (!registration || !registration->accepted()) {
          ++not_registered;
        } else {
          const Eigen::Vector2d centre((width - 1) / 2.0, (height - 1) / 2.0);
          const double shift_px =
              (ApplyHomography(registration->homography_b_from_a, centre) - centre).norm();
          estimates.push_back(shift_px * height_m / step_m);
        }
      }
    }
    previous = std::move(*image);
  }
  if (estimates.empty() && without_height > 0 && short_steps == 0 && not_registered == 0) {
    return fail(
        fmt::format("no height above ground of at least {} m (poses.csv height_agl_m or rel_alt_m)",
                    options.min_height_m));
  }
  if (static_cast<int>(estimates.size()) < options.min_pairs) {
    return fail(fmt::format(
        "{} consecutive pairs registered with a GPS step of at least {} m and a height above "
        "ground, {} needed ({} not registered, {} steps shorter, {} without a height)",
        estimates.size(), options.min_baseline_m, options.min_pairs, not_registered, short_steps,
        without_height));
  }
  const double fx_px = Quantile(estimates, 0.5);
  c.intrinsics = CameraIntrinsics::Centred(width, height, fx_px);
  c.pairs = static_cast<int>(estimates.size());
  c.spread = (Quantile(estimates, 0.75) - Quantile(estimates, 0.25)) / fx_px;
  if (!(c.spread <= options.max_spread)) {
    return fail(fmt::format(
        "the {} pairs' estimates disagree (interquartile spread {:.2f} of the median {:.1f} px, "
        "at most {})",
        c.pairs, c.spread, fx_px, options.max_spread));
  }
  c.note = fmt::format(
      "self-calibration from the first {} frames, the median of {} pairs' image shift x height "
      "above ground / GPS step (interquartile spread {:.1f} % of it): fx {:.1f} px at {}x{}",
      n, c.pairs, 100 * c.spread, fx_px, width, height);
  return c;
}

}  // namespace aeroasis
