#include "aeroasis/perception/place_recognition.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>

#include "hamming_match.hpp"

namespace aeroasis {

const ParameterTable<PlaceRecognitionOptions>& PlaceRecognitionOptions::Parameters() {
  static const ParameterTable<PlaceRecognitionOptions> table({
      {"descriptors_per_keyframe", &PlaceRecognitionOptions::descriptors_per_keyframe,
       ParameterRange::Closed(50, 10000), "", "strongest ORB descriptors kept per keyframe"},
      {"query_descriptors", &PlaceRecognitionOptions::query_descriptors,
       ParameterRange::Closed(50, 10000), "", "strongest ORB descriptors used from a query"},
      {"max_match_distance_bits", &PlaceRecognitionOptions::max_match_distance_bits,
       ParameterRange::Closed(1, 128), "bits", "a vote's nearest neighbour at most this far apart"},
      {"ratio_test", &PlaceRecognitionOptions::ratio_test, ParameterRange::OpenClosed(0, 1), "",
       "and below this times the second nearest in the same keyframe"},
      {"min_votes", &PlaceRecognitionOptions::min_votes, ParameterRange::Closed(1, 10000), "",
       "a keyframe with fewer votes is not a candidate"},
      {"max_keyframes", &PlaceRecognitionOptions::max_keyframes, ParameterRange::Closed(1, 1000000),
       "", "keyframes indexed at most; beyond it the oldest leave"},
  });
  return table;
}

Status PlaceRecognitionOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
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
