// The science worker: results in capture order after the latency, a bounded queue, and waits
// that time out instead of hanging the flight loop.
#include "science_worker.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <future>

namespace aeroasis {
namespace {

CapturedImage Frame(MissionTime t) {
  CapturedImage image;
  image.metadata.t = t;
  return image;
}

ScienceFrameResult Analysed(const std::string& id) {
  ScienceFrameResult r;
  r.product_id = id;
  return r;
}

TEST(ScienceWorker, HandsResultsBackInCaptureOrderOnlyOnceTheLatencyHasPassed) {
  ScienceWorker worker(
      [](const CapturedImage& image, MissionTime t) {
        return Result<ScienceFrameResult>(
            Analysed(std::to_string(static_cast<int>(t)) + (image.metadata.t == t ? "" : "?")));
      },
      30);
  ASSERT_TRUE(worker.Submit(Frame(10), 10));
  ASSERT_TRUE(worker.Submit(Frame(20), 20));
  EXPECT_TRUE(worker.TakeDue(39).empty());
  const auto due = worker.TakeDue(40);
  ASSERT_EQ(due.size(), 1u);
  ASSERT_TRUE(due[0].result);
  EXPECT_EQ(due[0].result->product_id, "10");
  const auto rest = worker.TakeDue(1000);
  ASSERT_EQ(rest.size(), 1u);
  EXPECT_EQ(rest[0].result->product_id, "20");
}

TEST(ScienceWorker, AStuckAnalysisIsHandedBackFailedAfterTheTimeOutAndItsLateResultDropped) {
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<int> analysed{0};
  ScienceWorker worker(
      [&](const CapturedImage&, MissionTime t) {
        if (t == 10) released.wait();  // the first frame is stuck
        ++analysed;
        return Result<ScienceFrameResult>(Analysed(std::to_string(static_cast<int>(t))));
      },
      30, 8, 0.2);
  ASSERT_TRUE(worker.Submit(Frame(10), 10));
  ASSERT_TRUE(worker.Submit(Frame(20), 20));
  auto due = worker.TakeDue(45);  // frame 10 is due and stuck
  ASSERT_EQ(due.size(), 1u);
  ASSERT_FALSE(due[0].result);
  EXPECT_NE(due[0].result.error().message.find("t=10.0 s timed out"), std::string::npos)
      << due[0].result.error().message;
  EXPECT_FALSE(worker.Drain());  // frame 20 waits behind the stuck one
  release.set_value();
  EXPECT_TRUE(worker.Drain());
  due = worker.TakeDue(1000);
  ASSERT_EQ(due.size(), 1u);  // frame 10's late result is not handed back twice
  ASSERT_TRUE(due[0].result);
  EXPECT_EQ(due[0].result->product_id, "20");
  EXPECT_EQ(analysed.load(), 2);
}

TEST(ScienceWorker, AFullQueueRefusesAFrameAfterTheTimeOutNamingIt) {
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::promise<void> started;
  std::atomic<bool> first{true};
  ScienceWorker worker(
      [&](const CapturedImage&, MissionTime t) {
        if (first.exchange(false)) {
          started.set_value();
          released.wait();
        }
        return Result<ScienceFrameResult>(Analysed(std::to_string(static_cast<int>(t))));
      },
      30, 1, 0.2);
  ASSERT_TRUE(worker.Submit(Frame(10), 10));
  started.get_future().wait();                // frame 10 is with the worker
  ASSERT_TRUE(worker.Submit(Frame(20), 20));  // the one place in the queue
  const Status refused = worker.Submit(Frame(30), 30);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("t=30.0 s not analysed: the queue stayed full (1 frames)"),
            std::string::npos)
      << refused.error().message;
  release.set_value();
  EXPECT_TRUE(worker.Drain());
  EXPECT_EQ(worker.TakeDue(1000).size(), 2u);
}

}  // namespace
}  // namespace aeroasis
