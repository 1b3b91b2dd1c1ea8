#include "aeroasis/analysis/data_quality.hpp"

#include <fmt/format.h>

#include <cassert>
#include <cmath>

#include "aeroasis/perception/feature_extraction.hpp"

namespace aeroasis {

const ParameterTable<DataQualityOptions>& DataQualityOptions::Parameters() {
  static const ParameterTable<DataQualityOptions> table({
      {"max_nodata_fraction", &DataQualityOptions::max_nodata_fraction,
       ParameterRange::Closed(0, 1), "", "more no-data fill than this makes the image bad"},
      {"max_saturated_fraction", &DataQualityOptions::max_saturated_fraction,
       ParameterRange::Closed(0, 1), "", "more saturated pixels than this makes the image bad"},
      {"max_black_fraction", &DataQualityOptions::max_black_fraction, ParameterRange::Closed(0, 1),
       "", "more black-clipped pixels (not fill) than this makes the image bad"},
      {"min_fine_to_coarse_ratio", &DataQualityOptions::min_fine_to_coarse_ratio,
       ParameterRange::AtLeast(0), "",
       "blurred below this Gabor amplitude ratio (4 px over 8 px wavelength)"},
      {"min_grey_std", &DataQualityOptions::min_grey_std, ParameterRange::Closed(0, 1),
       "reflectance", "featureless below this contrast"},
  });
  return table;
}

Status DataQualityOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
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
