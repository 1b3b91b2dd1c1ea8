#pragma once
#include <cassert>
#include <cmath>

namespace aeroasis {

// Seconds since mission start. Mission logic reads time only from a SimClock (or from a recorded
// flight's timestamps), never from the wall clock, so every run is reproducible.
using MissionTime = double;

class SimClock {
 public:
  explicit SimClock(MissionTime start_s = 0.0) : now_s_(start_s) {}
  MissionTime Now() const { return now_s_; }
  void Advance(double dt_s) {
    assert(dt_s >= 0.0 && std::isfinite(dt_s));
    now_s_ += dt_s;
  }
  void AdvanceTo(MissionTime t_s) {
    assert(t_s >= now_s_);
    now_s_ = t_s;
  }

 private:
  MissionTime now_s_;
};

}  // namespace aeroasis
