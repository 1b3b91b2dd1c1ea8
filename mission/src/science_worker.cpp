#include "science_worker.hpp"

#include <fmt/format.h>

#include <cassert>
#include <exception>

namespace aeroasis {

ScienceWorker::ScienceWorker(Analysis analyse, double latency_s, std::size_t capacity,
                             double timeout_s)
    : analyse_(std::move(analyse)),
      latency_s_(latency_s),
      capacity_(capacity),
      timeout_(timeout_s),
      thread_([this] { Run(); }) {
  assert(capacity > 0 && timeout_s > 0);
}

ScienceWorker::~ScienceWorker() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

Status ScienceWorker::Submit(CapturedImage image, MissionTime captured_s) {
  {
    std::unique_lock lock(mutex_);
    if (!done_.wait_for(lock, timeout_, [&] { return jobs_.size() < capacity_; })) {
      return Fail(fmt::format(
          "science frame captured at t={:.1f} s not analysed: the queue stayed full ({} frames) "
          "for {:.0f} s",
          captured_s, capacity_, timeout_.count()));
    }
    jobs_.push_back({std::move(image), captured_s});
    unfinished_s_.push_back(captured_s);
  }
  wake_.notify_one();
  return {};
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
    // It is due: wait for it, but not for ever.
    if (!done_.wait_for(lock, timeout_, [&] { return !results_.empty(); })) {
      const MissionTime stuck = unfinished_s_.front();
      unfinished_s_.pop_front();
      abandoned_s_.push_back(stuck);
      due.push_back({stuck, Fail(fmt::format("analysis of the science frame captured at t={:.1f} "
                                             "s timed out after {:.0f} s",
                                             stuck, timeout_.count()))});
    }
  }
  return due;
}

Status ScienceWorker::Drain() {
  std::unique_lock lock(mutex_);
  if (!done_.wait_for(lock, timeout_, [&] { return unfinished_s_.empty(); })) {
    return Fail(fmt::format("science analysis: {} frames still unfinished after {:.0f} s",
                            unfinished_s_.size(), timeout_.count()));
  }
  return {};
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
    done_.notify_all();  // room in the queue
    AnalysedFrame frame{job.captured_s, Fail("")};
    try {
      frame.result = analyse_(job.image, job.captured_s);
    } catch (const std::exception& e) {
      // An exception here would end the process (it cannot reach main from this thread): the
      // frame fails instead, and the flight loop reports it as it reports any failed frame.
      frame.result = Fail(fmt::format("science frame captured at t={:.1f} s: unexpected error: {}",
                                      job.captured_s, e.what()));
    }
    {
      std::lock_guard lock(mutex_);
      if (!abandoned_s_.empty()) {  // the oldest frames are the abandoned ones
        abandoned_s_.pop_front();   // handed back failed already
      } else {
        results_.push_back(std::move(frame));
        unfinished_s_.pop_front();
      }
    }
    done_.notify_all();
  }
}

}  // namespace aeroasis
