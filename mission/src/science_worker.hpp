#pragma once
// Onboard analysis beside the flight loop: science frames are analysed on a thread of their own,
// in capture order, while navigation, the executive and the planner go on. A frame's result is
// handed back a fixed mission-time latency after its capture (the flight loop waits for it if the
// thread is behind), so a run is the same whatever the machine's speed: same seed, same events.
// The queue is bounded and every wait has a wall-clock time-out: a stuck analysis becomes a failed
// frame the flight loop reports, never a hung mission.
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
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
  // Analyses one frame (OnboardScience::ProcessFrame in a mission). While the worker runs, only it
  // calls `analyse`, so what it touches is the worker's until Drain() returns (the downlink and the
  // sonde products use the store then).
  using Analysis = std::function<Result<ScienceFrameResult>(const CapturedImage&, MissionTime)>;
  // `capacity`: frames waiting at most; `timeout_s`: wall seconds any one wait may take.
  ScienceWorker(Analysis analyse, double latency_s, std::size_t capacity = 64,
                double timeout_s = 300);
  ~ScienceWorker();
  ScienceWorker(const ScienceWorker&) = delete;
  ScienceWorker& operator=(const ScienceWorker&) = delete;

  // Errors: the queue stayed full for the time-out (the frame is not analysed).
  Status Submit(CapturedImage image, MissionTime captured_s);
  // The results of the frames captured at or before now - latency, in capture order. A frame
  // whose analysis outlasts the time-out is handed back failed (its late result is dropped).
  std::vector<AnalysedFrame> TakeDue(MissionTime now);
  // Waits until every submitted frame is analysed; their results stay queued for TakeDue.
  // Errors: the time-out passed first.
  Status Drain();

 private:
  struct Job {
    CapturedImage image;
    MissionTime captured_s = 0;
  };
  void Run();

  Analysis analyse_;
  double latency_s_;
  std::size_t capacity_;
  std::chrono::duration<double> timeout_;
  std::deque<MissionTime> abandoned_s_;  // frames handed back failed; their results are dropped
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
