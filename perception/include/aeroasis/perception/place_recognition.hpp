#pragma once
// Place recognition over keyframes by appearance: which earlier keyframes show the
// ground a new frame shows, whatever the navigation estimate says about where the frame is.
//
// Each keyframe is indexed by its strongest ORB descriptors (rotation-invariant binary
// descriptors, already extracted for registration). A query votes for a keyframe with every one
// of its own strongest descriptors whose nearest neighbour in that keyframe is DISTINCTIVE --
// within max_match_distance_bits, and below ratio_test times the second nearest in the same
// keyframe -- each keyframe descriptor taking at most one vote. The ratio test is per keyframe,
// not over the whole index: successive keyframes overlap, and the same ground point in two of
// them would otherwise veto itself. Between unrelated images a descriptor of 256 bits rarely
// passes both tests, so chance votes stay few; a keyframe over the same ground gets tens.
// Exact (brute-force Hamming, the registration's kernels), so deterministic, and it needs no
// vocabulary trained on other data; the cost is linear in the keyframes indexed, bounded by
// max_keyframes (the oldest leave first). The votes only rank: a candidate is a place match
// once its registration (homography RANSAC and the quality gate) verifies it.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/image_registration.hpp"

namespace aeroasis {

struct PlaceRecognitionOptions {
  // Strongest ORB descriptors kept per keyframe (32 bytes each), and used from a query.
  int descriptors_per_keyframe = 1000;
  int query_descriptors = 1000;
  // A vote's nearest neighbour: at most this many of 256 bits apart, and below ratio_test times
  // the second nearest in the same keyframe.
  int max_match_distance_bits = 48;
  double ratio_test = 0.8;
  // A keyframe with fewer votes is not a candidate (chance agreement of unrelated ground).
  int min_votes = 15;
  // Keyframes indexed at most; beyond it the oldest leave (memory and query time stay bounded).
  int max_keyframes = 2000;

  static const ParameterTable<PlaceRecognitionOptions>& Parameters();
  Status Validate(std::string_view source = "place_recognition") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// A keyframe that looks like the query.
struct PlaceCandidate {
  int keyframe_id = 0;
  int votes = 0;  // distinctive descriptor matches
};

class PlaceIndex {
 public:
  // The options must be valid (Validate()); the navigator checks them with its own.
  explicit PlaceIndex(PlaceRecognitionOptions options = {});

  const PlaceRecognitionOptions& options() const { return options_; }
  // Indexes a keyframe under `keyframe_id` (increasing from one call to the next). A frame without
  // ORB descriptors is not indexed: false.
  bool Add(int keyframe_id, const FrameKeypoints& keyframe);
  // Drops a keyframe (no longer matchable); an id not indexed is ignored.
  void Remove(int keyframe_id);
  // The indexed keyframes with at least min_votes votes for the query, most votes first (equal
  // votes: the older keyframe first), at most max_results.
  std::vector<PlaceCandidate> Query(const FrameKeypoints& query, int max_results) const;

  int size() const { return static_cast<int>(entries_.size()); }
  std::size_t memory_bytes() const;

 private:
  struct Entry {
    int keyframe_id = 0;
    std::vector<std::uint64_t> descriptors;  // four words each
  };
  // Votes of the query descriptors for one entry.
  int Votes(const std::vector<std::uint64_t>& query, const Entry& entry) const;

  PlaceRecognitionOptions options_;
  std::vector<Entry> entries_;  // by increasing id
};

}  // namespace aeroasis
