#pragma once
// The terrain reconstruction's pair geometry (internal): how long its essential-matrix RANSAC
// searches.
#include <cstddef>

namespace aeroasis::terrain_internal {

// The essential-matrix RANSAC: its confidence, and the most samples it draws.
inline constexpr double kEpipolarConfidence = 0.999;
inline constexpr int kMaxEpipolarSamples = 1000;

// Samples (of five pairs) enough to draw, at kEpipolarConfidence, one of inliers alone when
// min_inliers of the `tracked` pairs agree on a model: a pair with fewer inliers adds nothing, so
// searching on for one (up to kMaxEpipolarSamples: the terrain's most costly frames) is wasted.
// RANSAC stops as soon as its best model needs no more samples than this, so a pair with
// min_inliers or more gets the model it got without the bound.
int EpipolarSamplesToFind(int min_inliers, std::size_t tracked);

}  // namespace aeroasis::terrain_internal
