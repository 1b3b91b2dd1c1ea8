#include "campaign_task.hpp"

#include <fmt/format.h>
#include <sys/resource.h>

#include <chrono>
#include <exception>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_text.hpp"
#include "mission_summary.hpp"

namespace aeroasis::apps {
namespace {

namespace fs = std::filesystem;

Result<MissionResult> Fly(const Scenario& scenario, const fs::path& dir,
                          const campaign::CampaignTask& task, const TaskSlot& slot) {
  const auto start = std::chrono::steady_clock::now();
  auto policy = PolicyNamed(task.policy);
  if (!policy) return tl::unexpected(policy.error());
  std::error_code ec;
  const fs::path run_dir = campaign::RunDir(dir, task);
  fs::create_directories(run_dir, ec);
  if (ec)
    return Fail(
        fmt::format("{}: cannot create the run folder: {}", run_dir.string(), ec.message()));
  fs::remove(campaign::FailurePath(dir, task), ec);  // an earlier try's; this one says anew
  Scenario s = scenario;
  s.seed = task.seed;
  MissionOptions options;
  options.policy = *policy;
  options.progress = false;
  Result<MissionResult> result = Fail("");
  try {
    result = RunMission(s, options);
  } catch (const std::exception& e) {
    // On a worker thread an exception would end the process without a word.
    result = Fail(fmt::format("unexpected error: {}", e.what()));
  }
  if (!result) return result;
  campaign::TaskTiming timing;
  timing.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  timing.cores = slot.cores;
  if (slot.own_process) timing.cpu_s = ProcessCpuSeconds();
  // The timing first: the summary is what marks the task done.
  if (auto w = campaign::WriteTaskTiming(dir, task, timing); !w) return tl::unexpected(w.error());
  if (auto w = WriteFileAtomically(campaign::SummaryPath(dir, task).string(),
                                   JsonText(MissionSummaryJson(*result), 2) + "\n");
      !w) {
    return tl::unexpected(w.error());
  }
  return result;
}

}  // namespace

double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const auto seconds = [](const timeval& t) { return t.tv_sec + 1e-6 * t.tv_usec; };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

Result<PlanningPolicy> PolicyNamed(std::string_view name) {
  for (PlanningPolicy p :
       {PlanningPolicy::kContinuous, PlanningPolicy::kStatic, PlanningPolicy::kOracle}) {
    if (name == PlanningPolicyName(p)) return p;
  }
  return Fail(fmt::format("policy: expected continuous, static or oracle, got '{}'", name));
}

Result<MissionResult> RunCampaignTask(const Scenario& scenario, const fs::path& dir,
                                      const campaign::CampaignTask& task, const TaskSlot& slot) {
  auto result = Fly(scenario, dir, task, slot);
  if (!result) {
    const std::string reason = result.error().message;
    if (auto w = campaign::WriteTaskFailure(dir, task, reason); !w) {
      return Fail(
          fmt::format("{} (and its failure could not be recorded: {})", reason, w.error().message));
    }
  }
  return result;
}

}  // namespace aeroasis::apps
