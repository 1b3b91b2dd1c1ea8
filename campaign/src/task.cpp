#include "aeroasis/campaign/task.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <exception>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_fields.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/statistics.hpp"

namespace aeroasis::campaign {
namespace {

namespace fs = std::filesystem;

// The onboard request stream of the seed's continuous run, read from its summary.json; when that
// run is not done, it is flown here first (and so done: its summary is the same whoever flies it).
Result<std::vector<OnboardRequestRecord>> ContinuousStream(const Scenario& scenario,
                                                           const fs::path& dir,
                                                           const CampaignTask& task,
                                                           const TaskSlot& slot) {
  CampaignTask continuous = task;
  continuous.policy = PlanningPolicyName(PlanningPolicy::kContinuous);
  continuous.index = task.index - task.index % kPolicies.size();
  const fs::path path = SummaryPath(dir, continuous);
  if (!fs::exists(path)) {
    spdlog::info(
        "seed {} {}: the seed's continuous run is not done; flying it first for its "
        "onboard stream",
        task.seed, task.policy);
    auto flown = RunCampaignTask(scenario, dir, continuous, slot);
    if (!flown) return tl::unexpected(flown.error());
    return flown->onboard_requests;
  }
  auto summary = ReadJsonObjectFile(path);
  if (!summary) return tl::unexpected(summary.error());
  return OnboardRequestsFromSummary(*summary, path.string());
}

Result<MissionResult> Fly(const Scenario& scenario, const fs::path& dir, const CampaignTask& task,
                          const TaskSlot& slot) {
  auto policy = PolicyNamed(task.policy);
  if (!policy) return tl::unexpected(policy.error());
  // Every policy of a seed sees the continuous run's onboard science stream: the same onboard
  // goals at the same times, so the policies differ only in how they plan.
  std::optional<std::vector<OnboardRequestRecord>> stream;
  if (*policy != PlanningPolicy::kContinuous) {
    auto read = ContinuousStream(scenario, dir, task, slot);
    if (!read) {
      return Fail(fmt::format("the onboard stream of seed {}'s continuous run: {}", task.seed,
                              read.error().message));
    }
    stream = std::move(*read);
  }
  const auto start = std::chrono::steady_clock::now();
  std::error_code ec;
  const fs::path run_dir = RunDir(dir, task);
  fs::create_directories(run_dir, ec);
  if (ec)
    return Fail(
        fmt::format("{}: cannot create the run folder: {}", run_dir.string(), ec.message()));
  fs::remove(FailurePath(dir, task), ec);  // an earlier try's; this one says anew
  Scenario s = scenario;
  s.seed = task.seed;
  MissionOptions options;
  options.policy = *policy;
  options.progress = false;
  options.onboard_request_stream = std::move(stream);
  options.terrain = slot.terrain;
  Result<MissionResult> result = Fail("");
  try {
    result = RunMission(s, options);
  } catch (const std::exception& e) {
    // On a worker thread an exception would end the process without a word.
    result = Fail(fmt::format("unexpected error: {}", e.what()));
  }
  if (!result) return result;
  TaskTiming timing;
  timing.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  timing.cores = slot.cores;
  if (slot.own_process) timing.cpu_s = ProcessCpuSeconds();
  // The timing first: the summary is what marks the task done.
  if (auto w = WriteTaskTiming(dir, task, timing); !w) return tl::unexpected(w.error());
  if (auto w = WriteFileAtomically(SummaryPath(dir, task).string(),
                                   JsonText(MissionSummaryJson(*result), 2) + "\n");
      !w) {
    return tl::unexpected(w.error());
  }
  return result;
}

}  // namespace

Result<PlanningPolicy> PolicyNamed(std::string_view name) {
  for (PlanningPolicy p :
       {PlanningPolicy::kContinuous, PlanningPolicy::kStatic, PlanningPolicy::kOracle}) {
    if (name == PlanningPolicyName(p)) return p;
  }
  return Fail(fmt::format("policy: expected continuous, static or oracle, got '{}'", name));
}

Result<MissionResult> RunCampaignTask(const Scenario& scenario, const fs::path& dir,
                                      const CampaignTask& task, const TaskSlot& slot) {
  auto result = Fly(scenario, dir, task, slot);
  if (!result) {
    const std::string reason = result.error().message;
    if (auto w = WriteTaskFailure(dir, task, reason); !w) {
      return Fail(
          fmt::format("{} (and its failure could not be recorded: {})", reason, w.error().message));
    }
  }
  return result;
}

RunOutcome RunTaskOfFolder(const fs::path& dir, std::size_t index) {
  auto spec = ReadSpec(dir);
  if (!spec) {
    spdlog::error("{}", spec.error().message);
    return RunOutcome::kRefusedInput;
  }
  auto task = TaskAt(*spec, index);
  if (!task) {
    spdlog::error("{}", task.error().message);
    return RunOutcome::kRefusedInput;
  }
  auto scenario = LoadScenario(spec->scenario);
  if (scenario && scenario->name != spec->scenario_name) {
    scenario = Fail(fmt::format("{}: name: expected {} (the campaign's scenario), got {}",
                                spec->scenario, spec->scenario_name, scenario->name));
  }
  if (!scenario) {
    spdlog::error("seed {} {}: {}", task->seed, task->policy, scenario.error().message);
    if (auto w = WriteTaskFailure(dir, *task, scenario.error().message); !w) {
      spdlog::error("{}", w.error().message);
    }
    return RunOutcome::kRefusedInput;
  }
  if (auto done = ReadTaskSummary(SummaryPath(dir, *task), *spec, *task)) {
    spdlog::info("seed {} {}: done already ({})", task->seed, task->policy,
                 SummaryPath(dir, *task).string());
    return RunOutcome::kSucceeded;
  }
  TaskSlot slot{1, true};
  if (const char* cpus = std::getenv("SLURM_CPUS_PER_TASK"))
    slot.cores = std::max(1, std::atoi(cpus));
  spdlog::info("seed {} {}: flying {} ({} cores)", task->seed, task->policy, spec->scenario,
               slot.cores);
  auto result = RunCampaignTask(*scenario, dir, *task, slot);
  if (!result) {
    spdlog::error("seed {} {}: {}", task->seed, task->policy, result.error().message);
    return RunOutcome::kFailedPartWay;
  }
  spdlog::info("seed {} {}: science value {:.1f}, {} goals, {:.1f} s wall", task->seed,
               task->policy, result->science_value, result->goals_achieved, result->wall_s);
  return RunOutcome::kSucceeded;
}

}  // namespace aeroasis::campaign
