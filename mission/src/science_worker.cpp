#include "science_worker.hpp"

#include <fmt/format.h>

#include <exception>

namespace aeroasis {

ScienceWorker::ScienceWorker(OnboardScience& science, double latency_s)
    : science_(science), latency_s_(latency_s), thread_([this] { Run(); }) {}

ScienceWorker::~ScienceWorker() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void ScienceWorker::Submit(CapturedImage image, MissionTime captured_s) {
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back({std::move(image), captured_s});
    unfinished_s_.push_back(captured_s);
  }
  wake_.notify_one();
}

std::vector<AnalysedFrame> ScienceWorker::TakeDue(MissionTime now) {
  std::vector<AnalysedFrame> due;
  std::unique_lock lock(mutex_);
  for (;;) {
    // Results come in capture order: the oldest frame not handed back is either finished (the
    // front of results_) or still with the worker (the front of unfinished_s_).
    if (!results_.empty()) {
      if (results_.front().captured_s + latency_s_ > now) break;
      due.push_back(std::move(results_.front()));
      results_.pop_front();
      continue;
    }
    if (unfinished_s_.empty() || unfinished_s_.front() + latency_s_ > now) break;
    done_.wait(lock, [&] { return !results_.empty(); });  // it is due: wait for it
  }
  return due;
}

void ScienceWorker::Drain() {
  std::unique_lock lock(mutex_);
  done_.wait(lock, [&] { return unfinished_s_.empty(); });
}

void ScienceWorker::Run() {
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // stopping, and nothing left
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    AnalysedFrame frame{job.captured_s, Fail("")};
    try {
      frame.result = science_.ProcessFrame(job.image, job.captured_s);
    } catch (const std::exception& e) {
      // An exception here would end the process (it cannot reach main from this thread): the
      // frame fails instead, and the flight loop reports it as it reports any failed frame.
      frame.result = Fail(fmt::format("science frame captured at t={:.1f} s: unexpected error: {}",
                                      job.captured_s, e.what()));
    }
    {
      std::lock_guard lock(mutex_);
      results_.push_back(std::move(frame));
      unfinished_s_.pop_front();
    }
    done_.notify_all();
  }
}

}  // namespace aeroasis
