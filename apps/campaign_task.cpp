#include "campaign_task.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <chrono>
#include <exception>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_fields.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/mission/mission.hpp"

namespace aeroasis::apps {
namespace {

namespace fs = std::filesystem;

// The onboard request stream of the seed's continuous run, read from its summary.json; when that
// run is not done, it is flown here first (and so done: its summary is the same whoever flies it).
Result<std::vector<OnboardRequestRecord>> ContinuousStream(const Scenario& scenario,
                                                           const fs::path& dir,
                                                           const campaign::CampaignTask& task,
                                                           const TaskSlot& slot) {
  campaign::CampaignTask continuous = task;
  continuous.policy = PlanningPolicyName(PlanningPolicy::kContinuous);
  continuous.index = task.index - task.index % campaign::kPolicies.size();
  const fs::path path = campaign::SummaryPath(dir, continuous);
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

Result<MissionResult> Fly(const Scenario& scenario, const fs::path& dir,
                          const campaign::CampaignTask& task, const TaskSlot& slot) {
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
  options.onboard_request_stream = std::move(stream);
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
