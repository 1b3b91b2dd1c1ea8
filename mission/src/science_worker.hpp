#pragma once
// Onboard analysis beside the flight loop: science frames are analysed on a thread of their own,
// in capture order, while navigation, the executive and the planner go on. A frame's result is
// handed back a fixed mission-time latency after its capture (the flight loop waits for it if the
// thread is behind), so a run is the same whatever the machine's speed: same seed, same events.
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "aeroasis/mission/onboard_science.hpp"

namespace aeroasis {

struct AnalysedFrame {
  MissionTime captured_s = 0;
  Result<ScienceFrameResult> result;
};

class ScienceWorker {
 public:
  // `science` must outlive the worker; while the worker runs, only it touches `science`, except
  // after Drain() (the downlink and the sonde products use the store then).
  ScienceWorker(OnboardScience& science, double latency_s);
  ~ScienceWorker();
  ScienceWorker(const ScienceWorker&) = delete;
  ScienceWorker& operator=(const ScienceWorker&) = delete;

  void Submit(CapturedImage image, MissionTime captured_s);
  // The results of the frames captured at or before now - latency, in capture order.
  std::vector<AnalysedFrame> TakeDue(MissionTime now);
  // Waits until every submitted frame is analysed; their results stay queued for TakeDue.
  void Drain();

 private:
  struct Job {
    CapturedImage image;
    MissionTime captured_s = 0;
  };
  void Run();

  OnboardScience& science_;
  double latency_s_;
  std::mutex mutex_;
  std::condition_variable wake_;  // a job arrived, or the worker is stopping
  std::condition_variable done_;  // a job finished
  std::deque<Job> jobs_;
  std::deque<AnalysedFrame> results_;
  std::deque<MissionTime> unfinished_s_;  // capture times of the frames not yet analysed
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace aeroasis
