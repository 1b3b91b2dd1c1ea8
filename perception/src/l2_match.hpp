#pragma once
// Exact brute-force two-nearest-neighbour search over SIFT descriptors (128 floats), internal to
// image_registration.cpp (and its test). OpenCV's SIFT rounds each element to an integer (0-255)
// and scales the descriptor to a norm of about 512, so every squared distance and dot product is an
// integer far below 2^24, exact in float in any order of summation: every kernel gives the same
// answer, and the search is exact where FLANN's k-d trees were approximate, at a fraction of their
// time on one core (FMA over eight train descriptors at a time).
#include <vector>

#include "hamming_match.hpp"

namespace aeroasis::registration_internal {

constexpr int kSiftDimensions = 128;

enum class L2Kernel { kPortable, kAvx2 };

// The kernels this CPU can run, the fastest first (kPortable always, last).
std::vector<L2Kernel> AvailableL2Kernels();

// Descriptors row-major, kSiftDimensions floats each; out has nq entries with SQUARED L2 distances
// (rounded to integers, exact for integer-valued descriptors). A train descriptor at the same
// distance as the current best or second does not replace it (the first in train order wins).
void L2TwoNearest(const float* query, int nq, const float* train, int nt, TwoNearest* out,
                  L2Kernel kernel);

}  // namespace aeroasis::registration_internal
