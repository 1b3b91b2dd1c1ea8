#pragma once
// Brute-force two-nearest-neighbour search over 256-bit binary descriptors (ORB), internal to
// image_registration.cpp (and its test). Debian's OpenCV is built for the baseline x86-64 ISA,
// whose software popcount makes its BFMatcher take ~50 ms for 2000 x 2000 descriptors; the kernels
// here use the CPU's popcount instructions, chosen at run time: POPCNT (~10 ms), AVX2 (a nibble
// lookup over four train descriptors at a time) and AVX-512's VPOPCNTQ over eight, where the CPU
// has them. Every kernel gives the same answer as the portable one.
#include <cstdint>
#include <vector>

namespace aeroasis::registration_internal {

// The two nearest train descriptors of one query (Hamming distance); best is -1 with fewer than
// one train descriptor, and a distance with no candidate is 1 << 30.
struct TwoNearest {
  int best = -1;
  int best_distance = 1 << 30;
  int second_distance = 1 << 30;
};

enum class HammingKernel { kPortable, kPopcnt, kAvx2, kAvx512 };

// The kernels this CPU can run, the fastest first (kPortable always, last).
std::vector<HammingKernel> AvailableHammingKernels();

// Descriptors as four 64-bit words each (row-major, 4 * n words); out has nq entries. A train
// descriptor at the same distance as the current best or second does not replace it (the first
// one in train order wins), in every kernel.
void HammingTwoNearest(const std::uint64_t* query, int nq, const std::uint64_t* train, int nt,
                       TwoNearest* out, HammingKernel kernel);

// The distance between two descriptors (four words each), with the CPU's popcount instruction
// where it has one: for matching within a search window, one pair at a time.
int HammingDistance(const std::uint64_t* a, const std::uint64_t* b);

}  // namespace aeroasis::registration_internal
