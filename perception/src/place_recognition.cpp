#include "aeroasis/perception/place_recognition.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>

#include "hamming_match.hpp"

namespace aeroasis {

Status PlaceRecognitionOptions::Validate() const {
  const auto bad = [](const char* field, const char* expected, double got) {
    return Fail(
        fmt::format("place recognition options: {}: expected {}, got {}", field, expected, got));
  };
  if (descriptors_per_keyframe < 50 || descriptors_per_keyframe > 10000) {
    return bad("descriptors_per_keyframe", "[50, 10000]", descriptors_per_keyframe);
  }
  if (query_descriptors < 50 || query_descriptors > 10000) {
    return bad("query_descriptors", "[50, 10000]", query_descriptors);
  }
  if (max_match_distance_bits < 1 || max_match_distance_bits > 128) {
    return bad("max_match_distance_bits", "[1, 128]", max_match_distance_bits);
  }
  if (!(ratio_test > 0 && ratio_test <= 1)) return bad("ratio_test", "(0, 1]", ratio_test);
  if (min_votes < 1 || min_votes > 10000) return bad("min_votes", "[1, 10000]", min_votes);
  if (max_keyframes < 1 || max_keyframes > 1000000) {
    return bad("max_keyframes", "[1, 1000000]", max_keyframes);
  }
  return Ok();
}

std::string PlaceRecognitionOptions::Describe() const {
  return fmt::format(
      "descriptors_per_keyframe={} query_descriptors={} max_match_distance_bits={} ratio_test={} "
      "min_votes={} max_keyframes={}",
      descriptors_per_keyframe, query_descriptors, max_match_distance_bits, ratio_test, min_votes,
      max_keyframes);
}

PlaceIndex::PlaceIndex(PlaceRecognitionOptions options) : options_(options) {
  assert(options_.Validate());
}

bool PlaceIndex::Add(int keyframe_id, const FrameKeypoints& keyframe) {
  assert(entries_.empty() || keyframe_id > entries_.back().keyframe_id);
  Entry entry{keyframe_id, StrongestBinaryDescriptors(keyframe, options_.descriptors_per_keyframe)};
  if (entry.descriptors.size() < 8) return false;  // fewer than two descriptors
  entries_.push_back(std::move(entry));
  if (static_cast<int>(entries_.size()) > options_.max_keyframes) entries_.erase(entries_.begin());
  return true;
}

void PlaceIndex::Remove(int keyframe_id) {
  std::erase_if(entries_, [keyframe_id](const Entry& e) { return e.keyframe_id == keyframe_id; });
}

std::size_t PlaceIndex::memory_bytes() const {
  std::size_t bytes = 0;
  for (const Entry& e : entries_) bytes += e.descriptors.size() * sizeof(std::uint64_t);
  return bytes;
}

int PlaceIndex::Votes(const std::vector<std::uint64_t>& query, const Entry& entry) const {
  using registration_internal::TwoNearest;
  static const registration_internal::HammingKernel kernel =
      registration_internal::AvailableHammingKernels().front();
  const int nq = static_cast<int>(query.size() / 4);
  const int nt = static_cast<int>(entry.descriptors.size() / 4);
  std::vector<TwoNearest> nearest(static_cast<std::size_t>(nq));
  registration_internal::HammingTwoNearest(query.data(), nq, entry.descriptors.data(), nt,
                                           nearest.data(), kernel);
  // One vote per keyframe descriptor: the query descriptor nearest to it claims it.
  std::vector<int> claimed(static_cast<std::size_t>(nt), -1);
  for (int i = 0; i < nq; ++i) {
    const TwoNearest& n = nearest[static_cast<std::size_t>(i)];
    if (n.best < 0 || n.best_distance > options_.max_match_distance_bits) continue;
    if (!(n.best_distance < options_.ratio_test * n.second_distance)) continue;
    int& owner = claimed[static_cast<std::size_t>(n.best)];
    if (owner < 0 || n.best_distance < nearest[static_cast<std::size_t>(owner)].best_distance) {
      owner = i;
    }
  }
  return static_cast<int>(
      std::count_if(claimed.begin(), claimed.end(), [](int owner) { return owner >= 0; }));
}

std::vector<PlaceCandidate> PlaceIndex::Query(const FrameKeypoints& query, int max_results) const {
  std::vector<PlaceCandidate> out;
  const std::vector<std::uint64_t> q =
      StrongestBinaryDescriptors(query, options_.query_descriptors);
  if (q.size() < 4 || max_results <= 0) return out;
  for (const Entry& e : entries_) {
    const int votes = Votes(q, e);
    if (votes >= options_.min_votes) out.push_back({e.keyframe_id, votes});
  }
  // Stable: equal votes keep the index order (older first).
  std::stable_sort(out.begin(), out.end(), [](const PlaceCandidate& a, const PlaceCandidate& b) {
    return a.votes > b.votes;
  });
  if (static_cast<int>(out.size()) > max_results) out.resize(static_cast<std::size_t>(max_results));
  return out;
}

}  // namespace aeroasis
