#include "aeroasis/analysis/data_quality.hpp"

#include <fmt/format.h>

#include <cassert>
#include <cmath>

#include "aeroasis/perception/feature_extraction.hpp"

namespace aeroasis {

Status DataQualityOptions::Validate() const {
  auto fraction = [](const char* field, double v) -> Status {
    if (!std::isfinite(v) || v < 0 || v > 1) {
      return Fail(fmt::format("DataQualityOptions.{} = {}: expected 0 .. 1", field, v));
    }
    return Ok();
  };
  for (const Status& s : {fraction("max_nodata_fraction", max_nodata_fraction),
                          fraction("max_saturated_fraction", max_saturated_fraction),
                          fraction("max_black_fraction", max_black_fraction),
                          fraction("min_grey_std", min_grey_std)}) {
    if (!s) return s;
  }
  if (!std::isfinite(min_fine_to_coarse_ratio) || min_fine_to_coarse_ratio < 0) {
    return Fail(fmt::format("DataQualityOptions.min_fine_to_coarse_ratio = {}: expected >= 0",
                            min_fine_to_coarse_ratio));
  }
  return Ok();
}

const char* DataQualityIssueName(DataQualityIssue issue) {
  switch (issue) {
    case DataQualityIssue::kNoDataFill:
      return "nodata_fill";
    case DataQualityIssue::kSaturated:
      return "saturated";
    case DataQualityIssue::kBlackClipped:
      return "black_clipped";
    case DataQualityIssue::kBlurred:
      return "blurred";
    case DataQualityIssue::kFeatureless:
      return "featureless";
  }
  return "unknown";
}

namespace {

double Feature(const std::vector<double>& f, int channels, const char* name) {
  const std::optional<int> i = FeatureIndex(channels, name);
  assert(i && static_cast<std::size_t>(*i) < f.size());
  return f[static_cast<std::size_t>(*i)];
}

}  // namespace

std::string DataQuality::Describe() const {
  std::string out;
  for (const DataQualityIssue i : issues) {
    if (!out.empty()) out += ' ';
    out += DataQualityIssueName(i);
  }
  return out;
}

DataQuality AssessDataQuality(const std::vector<double>& features, int channels,
                              const DataQualityOptions& options) {
  DataQuality q;
  const double nodata = Feature(features, channels, "nodata_fraction");
  const double saturated = Feature(features, channels, "saturated_fraction");
  const double black = Feature(features, channels, "black_fraction");
  const double fine = Feature(features, channels, "gabor_w4_mean");
  const double coarse = Feature(features, channels, "gabor_w8_mean");
  const double contrast = Feature(features, channels, "grey_std");
  q.usable_fraction = Feature(features, channels, "valid_fraction");
  if (nodata > options.max_nodata_fraction) q.issues.push_back(DataQualityIssue::kNoDataFill);
  if (saturated > options.max_saturated_fraction) {
    q.issues.push_back(DataQualityIssue::kSaturated);
  }
  // Fill is black too; only clipping beyond it is an exposure problem.
  if (black - nodata > options.max_black_fraction) {
    q.issues.push_back(DataQualityIssue::kBlackClipped);
  }
  if (contrast < options.min_grey_std) {
    q.issues.push_back(DataQualityIssue::kFeatureless);
  } else if (coarse > 0 && fine / coarse < options.min_fine_to_coarse_ratio) {
    q.issues.push_back(DataQualityIssue::kBlurred);
  }
  q.bad = !q.issues.empty();
  return q;
}

}  // namespace aeroasis
