#include "aeroasis/campaign/campaign.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <thread>

#include "aeroasis/campaign/engines.hpp"
#include "aeroasis/campaign/results.hpp"
#include "aeroasis/mission/scenario.hpp"

namespace aeroasis::campaign {

namespace fs = std::filesystem;

const char* CampaignEngineName(CampaignEngine engine) {
  switch (engine) {
    case CampaignEngine::kLocal:
      return "local";
    case CampaignEngine::kSlurm:
      return "slurm";
  }
  return "?";
}

RunOutcome CollectCampaignFolder(const CampaignFolder& folder) {
  const BootstrapOptions bootstrap;
  spdlog::info("bootstrap: {} resamples, {:.0f}% percentile intervals, seed {}",
               bootstrap.resamples, 100 * bootstrap.confidence, bootstrap.seed);
  auto outcome = CollectCampaign(folder, bootstrap);
  if (!outcome) {
    spdlog::error("{}", outcome.error().message);
    return RunOutcome::kFailedPartWay;
  }
  if (!outcome->not_done.empty()) {
    for (const TaskStatus& s : outcome->not_done) {
      spdlog::error("{}", DescribeNotDone(s));
    }
    spdlog::error(
        "{}: {} of {} tasks not done: campaign.json not written (run the campaign again into "
        "this folder to run only those)",
        folder.dir().string(), outcome->not_done.size(), Tasks(folder.spec()).size());
    return RunOutcome::kFailedPartWay;
  }
  fmt::print("{}", PolicyTable(*outcome->results));
  if (outcome->timing) {
    spdlog::info("{} missions, {:.0f} core-seconds: {:.1f} missions per core-hour{}",
                 outcome->timing->tasks, outcome->timing->core_s,
                 outcome->timing->missions_per_core_hour,
                 outcome->timing->missions_per_cpu_hour
                     ? fmt::format(", {:.1f} per CPU-hour", *outcome->timing->missions_per_cpu_hour)
                     : "");
  }
  spdlog::info("wrote {}, {}", (folder.dir() / "campaign.json").string(),
               (folder.dir() / "campaign.html").string());
  return RunOutcome::kSucceeded;
}

RunOutcome CollectCampaignFolder(const fs::path& dir) {
  auto folder = CampaignFolder::OpenExisting(dir);
  if (!folder) {
    spdlog::error("{}", folder.error().message);
    return RunOutcome::kRefusedInput;
  }
  return CollectCampaignFolder(*folder);
}

RunOutcome RunCampaign(const CampaignRunOptions& options) {
  if (auto s = options.slurm.Validate(); !s) {
    spdlog::error("{}", s.error().message);
    return RunOutcome::kRefusedInput;
  }
  auto scenario = LoadScenario(options.scenario);
  if (!scenario) {
    spdlog::error("{}", scenario.error().message);
    return RunOutcome::kRefusedInput;
  }
  const std::vector<std::string> embedded = EmbeddedScenarioNames();
  CampaignSpec spec;
  // A file is named by its absolute path: the tasks may run elsewhere (another folder, a node).
  spec.scenario = std::find(embedded.begin(), embedded.end(), options.scenario) != embedded.end()
                      ? options.scenario
                      : fs::absolute(options.scenario).lexically_normal().string();
  spec.scenario_name = scenario->name;
  spec.first_seed = scenario->seed;
  spec.runs = options.runs;
  if (auto s = spec.Validate(); !s) {
    spdlog::error("{}", s.error().message);
    return RunOutcome::kRefusedInput;
  }
  const fs::path dir(options.out_dir.empty() ? fmt::format("out/campaign-{}", scenario->name)
                                             : options.out_dir);
  auto folder = CampaignFolder::Open(dir, spec);
  if (!folder) {
    spdlog::error("{}", folder.error().message);
    return RunOutcome::kRefusedInput;
  }
  std::vector<CampaignTask> to_run;
  for (TaskStatus& s : ScanTasks(dir, spec)) {
    if (s.state != TaskState::kDone) to_run.push_back(std::move(s.task));
  }
  const std::size_t total = Tasks(spec).size();
  spdlog::info(
      "campaign {} ({}): {} seeds from {} x {} policies, {} done already, {} to run; "
      "engine {}, output {}",
      scenario->name, spec.scenario, spec.runs, spec.first_seed, kPolicies.size(),
      total - to_run.size(), to_run.size(), CampaignEngineName(options.engine), dir.string());
  if (options.engine == CampaignEngine::kSlurm) {
    const SlurmOptions& slurm = options.slurm;
    spdlog::info(
        "slurm: partition {}, account {}, time limit {}, {} cpus per task, memory {}, at most {} "
        "at once, poll every {:g} s",
        slurm.partition.empty() ? "(default)" : slurm.partition,
        slurm.account.empty() ? "(default)" : slurm.account,
        slurm.time_limit.empty() ? "(the partition's)" : slurm.time_limit, slurm.cpus_per_task,
        slurm.mem_mb > 0 ? fmt::format("{} MB", slurm.mem_mb) : "(default)",
        slurm.max_parallel > 0 ? std::to_string(slurm.max_parallel) : "(no limit)",
        slurm.poll_interval_s);
    if (const RunOutcome submitted = RunSlurmEngine(*folder, to_run, slurm, options.wait);
        submitted != RunOutcome::kSucceeded) {
      return submitted;
    }
    if (!options.wait) return RunOutcome::kSucceeded;
  } else if (!to_run.empty()) {
    const int workers = std::clamp(
        options.jobs > 0 ? options.jobs : static_cast<int>(std::thread::hardware_concurrency()), 1,
        static_cast<int>(to_run.size()));
    spdlog::info("local: {} workers", workers);
    RunLocalEngine(*scenario, dir, to_run, workers);
  }
  return CollectCampaignFolder(*folder);
}

}  // namespace aeroasis::campaign
