#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>

#include "aeroasis/campaign/engines.hpp"
#include "aeroasis/campaign/progress.hpp"
#include "aeroasis/campaign/task.hpp"
#include "aeroasis/core/statistics.hpp"

namespace aeroasis::campaign {

void RunLocalEngine(const Scenario& scenario, const std::filesystem::path& dir,
                    std::vector<CampaignTask> to_run, int workers) {
  const auto is_continuous = [](const CampaignTask& t) {
    return t.policy == PlanningPolicyName(PlanningPolicy::kContinuous);
  };
  std::stable_partition(to_run.begin(), to_run.end(), is_continuous);
  std::set<std::uint64_t> continuous_in_flight;  // seeds whose continuous run has not ended
  for (const CampaignTask& t : to_run)
    if (is_continuous(t)) continuous_in_flight.insert(t.seed);
  std::condition_variable continuous_ended;
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = ProcessCpuSeconds();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  std::atomic<std::size_t> next{0};
  std::mutex progress_mutex;
  std::condition_variable task_ended;
  ProgressReporter progress;
  ProgressCounts counts{static_cast<int>(to_run.size()), 0, 0, 0};
  // Every task flies the scenario's ground: made once, shared read-only by the workers. When it
  // cannot be made, each task fails with the reason.
  TaskSlot slot{1, false, nullptr};
  if (auto terrain = MakeScenarioTerrain(scenario)) slot.terrain = std::move(*terrain);
  auto worker = [&] {
    for (std::size_t j = next++; j < to_run.size(); j = next++) {
      const CampaignTask& task = to_run[j];
      {
        std::unique_lock lock(progress_mutex);
        if (!is_continuous(task))
          continuous_ended.wait(lock, [&] { return !continuous_in_flight.count(task.seed); });
        ++counts.running;
      }
      auto result = RunCampaignTask(scenario, dir, task, slot);
      {
        std::lock_guard lock(progress_mutex);
        --counts.running;
        ++(result ? counts.done : counts.failed);
        if (is_continuous(task)) continuous_in_flight.erase(task.seed);
      }
      continuous_ended.notify_all();
      if (result) {
        spdlog::debug("seed {} {}: science value {:.1f}, {} goals", task.seed, task.policy,
                      result->science_value, result->goals_achieved);
      } else {
        spdlog::warn("seed {} {}: failed: {}", task.seed, task.policy, result.error().message);
      }
      task_ended.notify_one();
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < workers; ++i) pool.emplace_back(worker);
  // Progress from this thread: on each task's end and once a second, so a heartbeat comes
  // through long missions too (the reporter paces the lines).
  {
    std::unique_lock lock(progress_mutex);
    while (counts.done + counts.failed < counts.to_run) {
      task_ended.wait_for(lock, std::chrono::seconds(1));
      if (auto line = progress.Update(counts, elapsed())) spdlog::info("{}", *line);
    }
    if (auto line = progress.Update(counts, elapsed(), /*force=*/true)) spdlog::info("{}", *line);
  }
  for (auto& t : pool) t.join();
  const double wall_s = elapsed();
  const double cpu_s = ProcessCpuSeconds() - cpu_start;
  if (counts.done > 0 && wall_s > 0 && cpu_s > 0) {
    spdlog::info(
        "{} missions in {:.1f} s on {} workers: {:.1f} missions per core-hour (elapsed x "
        "workers), {:.1f} per CPU-hour (the process's CPU time, {:.1f} s)",
        counts.done, wall_s, workers, counts.done / (wall_s * workers / 3600),
        counts.done / (cpu_s / 3600), cpu_s);
  }
}

}  // namespace aeroasis::campaign
