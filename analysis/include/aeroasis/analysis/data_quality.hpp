#pragma once
// Bad data: artefact images and regions -- no-data fill (a map projection's black border, a
// dropped packet), saturation, black clipping, blur, a featureless frame -- recognised from the
// data-quality and sharpness features so they are given no science value.
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

struct DataQualityOptions {
  // More no-data fill than this makes the image or region bad (HiRISE `edge` tiles are 40-50%
  // fill; 95% of the other tiles have under 20%).
  double max_nodata_fraction = 0.2;
  double max_saturated_fraction = 0.25;
  double max_black_fraction = 0.25;  // black-clipped pixels that are not fill
  // Blur: the Gabor amplitude at a 4 px wavelength over that at 8 px (gabor_w4_mean /
  // gabor_w8_mean) below this. Blur removes the finest scale first, so the ratio falls whatever
  // the scene's contrast; contrast-normalised edge measures (laplacian_rel_rms, gabor_w4_rel)
  // instead bottom out on 8-bit quantisation and overlap naturally smooth ground. Every HiRISE
  // tile is above 0.288 (1st percentile 0.31); a sharp synthetic texture is about 3, and the same
  // texture under a Gaussian blur of sigma 6 px 0.25. A single frame cannot tell blur from
  // ground smoother than anything seen: this catches defocus, not subtle softness.
  double min_fine_to_coarse_ratio = 0.27;
  // Contrast below this (grey_std, reflectance) is a featureless frame (a lens cap, a flat field).
  double min_grey_std = 2.0 / 255.0;
  static const ParameterTable<DataQualityOptions>& Parameters();
  Status Validate(std::string_view source = "quality") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

enum class DataQualityIssue {
  kNoDataFill,    // nodata_fraction above max_nodata_fraction
  kSaturated,     // saturated_fraction above max_saturated_fraction
  kBlackClipped,  // black_fraction (less the fill) above max_black_fraction
  kBlurred,       // gabor_w4_mean / gabor_w8_mean below min_fine_to_coarse_ratio
  kFeatureless,   // grey_std below min_grey_std
};
const char* DataQualityIssueName(DataQualityIssue issue);

struct DataQuality {
  bool bad = false;  // any issue
  std::vector<DataQualityIssue> issues;
  double usable_fraction = 1.0;  // valid_fraction: pixels that are not fill
  // "nodata_fill(0.46)" ..., empty when good.
  std::string Describe() const;
};

// From a feature vector of the FeatureNames(channels) layout (an image's or a region's).
DataQuality AssessDataQuality(const std::vector<double>& features, int channels,
                              const DataQualityOptions& options = {});

}  // namespace aeroasis
