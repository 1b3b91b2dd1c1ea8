#pragma once
// Whether a fallback tier of registration earns its cost on this flight.
//
// kOrbThenSift's coarse SIFT tier is tried on every pair ORB rejects. On faint fields it rescues
// most of them (Seneca's bare soil); where ORB fails because the frames barely overlap or the
// ground has no texture at all, it rescues almost none and each try costs a SIFT extraction and
// a FLANN match (a simulated mission's navigation camera: 24 rescues in 765 tries). The record
// keeps the tier's latest tries: once it has a window of them and its rescue rate over them is
// below a floor, the tier is left out, except on every probe_every-th pair that needs it, so the
// rate follows the terrain when it changes. The navigator's options declare the three values.
#include <algorithm>
#include <cassert>
#include <deque>

namespace aeroasis::registration_internal {

class TierRecord {
 public:
  TierRecord(double min_rescue_rate, int window_tries, int probe_every)
      : min_rescue_rate_(min_rescue_rate), window_tries_(window_tries), probe_every_(probe_every) {
    assert(window_tries >= 1 && probe_every >= 1);
  }

  // Whether the tier is left out: a full window of tries, rescuing too few.
  bool LeftOut() const {
    return static_cast<int>(recent_.size()) >= window_tries_ &&
           recent_rescue_rate() < min_rescue_rate_;
  }
  // Whether the next pair the tier before rejects should try this tier: a probe when due.
  bool WouldTry() const { return !LeftOut() || skipped_since_try_ + 1 >= probe_every_; }

  // A pair the tier before rejected tried this tier; `rescued` when this tier registered it.
  void Tried(bool rescued) {
    ++tries_;
    rescues_ += rescued ? 1 : 0;
    recent_.push_back(rescued);
    if (static_cast<int>(recent_.size()) > window_tries_) recent_.pop_front();
    skipped_since_try_ = 0;
  }

  // A pair the tier before rejected did not try this tier.
  void Skipped() {
    ++skipped_;
    ++skipped_since_try_;
  }

  // The rescue rate over the latest tries (1 before any).
  double recent_rescue_rate() const {
    if (recent_.empty()) return 1.0;
    return static_cast<double>(std::count(recent_.begin(), recent_.end(), true)) /
           static_cast<double>(recent_.size());
  }
  int tries() const { return tries_; }
  int rescues() const { return rescues_; }
  int skipped() const { return skipped_; }
  int window_tries() const { return window_tries_; }

 private:
  double min_rescue_rate_;
  int window_tries_;
  int probe_every_;
  std::deque<bool> recent_;
  int tries_ = 0;
  int rescues_ = 0;
  int skipped_ = 0;
  int skipped_since_try_ = 0;
};

}  // namespace aeroasis::registration_internal
