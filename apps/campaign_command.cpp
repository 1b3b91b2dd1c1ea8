// `aeroasis campaign`: Monte Carlo over wind realisations. Each seed is flown by three policies --
// the continuous planner, a static plan flown open-loop, and an oracle plan made with the true
// wind -- so the value of replanning is measured on the same weather. Each (seed, policy) is a
// task with a folder of its own (campaign/layout.hpp); an engine runs the tasks not done yet (on
// this machine's cores, or as a Slurm job array), and the collect step merges their summaries.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <set>
#include <thread>

#include "aeroasis/campaign/layout.hpp"
#include "aeroasis/campaign/progress.hpp"
#include "aeroasis/campaign/results.hpp"
#include "aeroasis/campaign/slurm.hpp"
#include "campaign_slurm.hpp"
#include "campaign_task.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

namespace fs = std::filesystem;

struct CampaignArgs {
  std::string scenario = "field-demo";
  int runs = 10;
  std::string out_dir;
  std::string engine = "local";
  int jobs = 0;  // 0: all cores
  campaign::SlurmOptions slurm;
  bool no_wait = false;
  std::string collect_dir;
  std::string task_dir;
  std::size_t task_index = 0;
};

// The local engine: `workers` threads take the tasks, the continuous runs first. A static or
// oracle run flies its seed's continuous onboard stream, so it waits for that run when one of the
// workers is flying it (each was taken before any static or oracle run: no wait can block all).
void RunLocally(const Scenario& scenario, const fs::path& dir,
                std::vector<campaign::CampaignTask> to_run, int workers) {
  const auto is_continuous = [](const campaign::CampaignTask& t) {
    return t.policy == PlanningPolicyName(PlanningPolicy::kContinuous);
  };
  std::stable_partition(to_run.begin(), to_run.end(), is_continuous);
  std::set<std::uint64_t> continuous_in_flight;  // seeds whose continuous run has not ended
  for (const campaign::CampaignTask& t : to_run)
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
  campaign::ProgressReporter progress;
  campaign::ProgressCounts counts{static_cast<int>(to_run.size()), 0, 0, 0};
  auto worker = [&] {
    for (std::size_t j = next++; j < to_run.size(); j = next++) {
      const campaign::CampaignTask& task = to_run[j];
      {
        std::unique_lock lock(progress_mutex);
        if (!is_continuous(task))
          continuous_ended.wait(lock, [&] { return !continuous_in_flight.count(task.seed); });
        ++counts.running;
      }
      auto result = RunCampaignTask(scenario, dir, task, TaskSlot{1, false});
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

// The collect step, shared by `collect` and the end of a run. Exit code 1 when a task is not done.
int Collect(const campaign::CampaignFolder& folder) {
  const campaign::BootstrapOptions bootstrap;
  spdlog::info("bootstrap: {} resamples, {:.0f}% percentile intervals, seed {}",
               bootstrap.resamples, 100 * bootstrap.confidence, bootstrap.seed);
  auto outcome = campaign::CollectCampaign(folder, bootstrap);
  if (!outcome) {
    spdlog::error("{}", outcome.error().message);
    return 1;
  }
  if (!outcome->not_done.empty()) {
    for (const campaign::TaskStatus& s : outcome->not_done) {
      spdlog::error("{}", campaign::DescribeNotDone(s));
    }
    spdlog::error(
        "{}: {} of {} tasks not done: campaign.json not written (run the campaign again into "
        "this folder to run only those)",
        folder.dir().string(), outcome->not_done.size(), campaign::Tasks(folder.spec()).size());
    return 1;
  }
  fmt::print("{}", campaign::PolicyTable(*outcome->results));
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
  return 0;
}

int RunCampaign(const CampaignArgs& args, bool slurm_options_given) {
  if (args.engine == "slurm" && args.jobs != 0) {
    spdlog::error("--jobs is for --engine local (a Slurm array runs as many tasks as it is given)");
    return 2;
  }
  if (args.engine == "local" && slurm_options_given) {
    spdlog::error(
        "--partition, --account, --time-limit, --cpus-per-task, --mem-mb, --max-parallel, "
        "--sbatch-arg, --poll-interval and --no-wait are for --engine slurm");
    return 2;
  }
  if (auto s = args.slurm.Validate(); !s) {
    spdlog::error("{}", s.error().message);
    return 2;
  }
  auto scenario = LoadScenario(args.scenario);
  if (!scenario) {
    spdlog::error("{}", scenario.error().message);
    return 2;
  }
  const std::vector<std::string> embedded = EmbeddedScenarioNames();
  campaign::CampaignSpec spec;
  // A file is named by its absolute path: the tasks may run elsewhere (another folder, a node).
  spec.scenario = std::find(embedded.begin(), embedded.end(), args.scenario) != embedded.end()
                      ? args.scenario
                      : fs::absolute(args.scenario).lexically_normal().string();
  spec.scenario_name = scenario->name;
  spec.first_seed = scenario->seed;
  spec.runs = args.runs;
  if (auto s = spec.Validate(); !s) {
    spdlog::error("{}", s.error().message);
    return 2;
  }
  const fs::path dir(args.out_dir.empty() ? fmt::format("out/campaign-{}", scenario->name)
                                          : args.out_dir);
  auto folder = campaign::CampaignFolder::Open(dir, spec);
  if (!folder) {
    spdlog::error("{}", folder.error().message);
    return 2;
  }
  std::vector<campaign::CampaignTask> to_run;
  for (campaign::TaskStatus& s : campaign::ScanTasks(dir, spec)) {
    if (s.state != campaign::TaskState::kDone) to_run.push_back(std::move(s.task));
  }
  const std::size_t total = campaign::Tasks(spec).size();
  spdlog::info(
      "campaign {} ({}): {} seeds from {} x {} policies, {} done already, {} to run; "
      "engine {}, output {}",
      scenario->name, spec.scenario, spec.runs, spec.first_seed, campaign::kPolicies.size(),
      total - to_run.size(), to_run.size(), args.engine, dir.string());
  if (args.engine == "slurm") {
    spdlog::info(
        "slurm: partition {}, account {}, time limit {}, {} cpus per task, memory {}, at most {} "
        "at once, poll every {:g} s",
        args.slurm.partition.empty() ? "(default)" : args.slurm.partition,
        args.slurm.account.empty() ? "(default)" : args.slurm.account,
        args.slurm.time_limit.empty() ? "(the partition's)" : args.slurm.time_limit,
        args.slurm.cpus_per_task,
        args.slurm.mem_mb > 0 ? fmt::format("{} MB", args.slurm.mem_mb) : "(default)",
        args.slurm.max_parallel > 0 ? std::to_string(args.slurm.max_parallel) : "(no limit)",
        args.slurm.poll_interval_s);
    if (const int code = RunSlurmEngine(*folder, to_run, args.slurm, !args.no_wait); code != 0) {
      return code;
    }
    if (args.no_wait) return 0;
  } else if (!to_run.empty()) {
    const int workers = std::clamp(
        args.jobs > 0 ? args.jobs : static_cast<int>(std::thread::hardware_concurrency()), 1,
        static_cast<int>(to_run.size()));
    spdlog::info("local: {} workers", workers);
    RunLocally(*scenario, dir, to_run, workers);
  }
  return Collect(*folder);
}

// One task of a campaign folder, in a process of its own (a Slurm array task).
int RunTask(const CampaignArgs& args) {
  const fs::path dir(args.task_dir);
  auto spec = campaign::ReadSpec(dir);
  if (!spec) {
    spdlog::error("{}", spec.error().message);
    return 2;
  }
  auto task = campaign::TaskAt(*spec, args.task_index);
  if (!task) {
    spdlog::error("{}", task.error().message);
    return 2;
  }
  auto scenario = LoadScenario(spec->scenario);
  if (scenario && scenario->name != spec->scenario_name) {
    scenario = Fail(fmt::format("{}: name: expected {} (the campaign's scenario), got {}",
                                spec->scenario, spec->scenario_name, scenario->name));
  }
  if (!scenario) {
    spdlog::error("seed {} {}: {}", task->seed, task->policy, scenario.error().message);
    if (auto w = campaign::WriteTaskFailure(dir, *task, scenario.error().message); !w) {
      spdlog::error("{}", w.error().message);
    }
    return 2;
  }
  if (auto done = campaign::ReadTaskSummary(campaign::SummaryPath(dir, *task), *spec, *task)) {
    spdlog::info("seed {} {}: done already ({})", task->seed, task->policy,
                 campaign::SummaryPath(dir, *task).string());
    return 0;
  }
  TaskSlot slot{1, true};
  if (const char* cpus = std::getenv("SLURM_CPUS_PER_TASK"))
    slot.cores = std::max(1, std::atoi(cpus));
  spdlog::info("seed {} {}: flying {} ({} cores)", task->seed, task->policy, spec->scenario,
               slot.cores);
  auto result = RunCampaignTask(*scenario, dir, *task, slot);
  if (!result) {
    spdlog::error("seed {} {}: {}", task->seed, task->policy, result.error().message);
    return 1;
  }
  spdlog::info("seed {} {}: science value {:.1f}, {} goals, {:.1f} s wall", task->seed,
               task->policy, result->science_value, result->goals_achieved, result->wall_s);
  return 0;
}

int CollectCommand(const CampaignArgs& args) {
  auto folder = campaign::CampaignFolder::OpenExisting(args.collect_dir);
  if (!folder) {
    spdlog::error("{}", folder.error().message);
    return 2;
  }
  return Collect(*folder);
}

}  // namespace

void RegisterCampaignCommand(CLI::App& app) {
  auto args = std::make_shared<CampaignArgs>();
  CLI::App* cmd = app.add_subcommand(
      "campaign", "Monte Carlo over wind realisations: continuous vs static vs oracle planning");
  cmd->add_option("--scenario", args->scenario, "embedded scenario name or a scenario YAML file")
      ->capture_default_str();
  cmd->add_option("--runs", args->runs, "seeds to fly (each by all three policies)")
      ->check(WholeNumberIn(1, 100000))
      ->capture_default_str();
  cmd->add_option("--out", args->out_dir,
                  "campaign folder (default: out/campaign-<scenario>); a campaign run again "
                  "into its folder runs only the tasks not done");
  cmd->add_option("--engine", args->engine, "where the missions run: local (this machine) or slurm")
      ->check(CLI::IsMember({"local", "slurm"}))
      ->capture_default_str();
  cmd->add_option("--jobs", args->jobs, "local: parallel missions (0, the default: all cores)")
      ->check(WholeNumberIn(0, 1024));
  std::vector<CLI::Option*> slurm_options = {
      cmd->add_option("--partition", args->slurm.partition, "slurm: the partition (sbatch -p)"),
      cmd->add_option("--account", args->slurm.account, "slurm: the account to charge (sbatch -A)"),
      cmd->add_option("--time-limit", args->slurm.time_limit,
                      "slurm: each array task's time limit (sbatch --time: minutes, H:M:S, D-H)"),
      cmd->add_option("--cpus-per-task", args->slurm.cpus_per_task,
                      "slurm: cores per array task (default 1)")
          ->check(WholeNumberIn(1, 1024)),
      cmd->add_option("--mem-mb", args->slurm.mem_mb, "slurm: memory per array task, MB")
          ->check(WholeNumberIn(1, 16777216)),
      cmd->add_option("--max-parallel", args->slurm.max_parallel,
                      "slurm: array tasks running at once (default: no limit)")
          ->check(WholeNumberIn(1, 100000)),
      cmd->add_option("--sbatch-arg", args->slurm.extra_args,
                      "slurm: a further sbatch option for the job array (repeatable), e.g. "
                      "--sbatch-arg=--qos=long")
          ->allow_extra_args(false),
      cmd->add_option("--poll-interval", args->slurm.poll_interval_s,
                      "slurm: seconds between looks at the queue (default 10)")
          ->check(NumberIn(1, 600, "s")),
      cmd->add_flag("--no-wait", args->no_wait,
                    "slurm: submit and return; run `aeroasis campaign collect DIR` later")};

  CLI::App* collect = cmd->add_subcommand(
      "collect", "merge a campaign folder's task summaries into campaign.json and campaign.html");
  collect->add_option("DIR", args->collect_dir, "the campaign folder")->required();
  // Internal: what each Slurm array task runs. Hidden from --help (an empty group).
  CLI::App* run_task = cmd->add_subcommand("run-task", "run one task of a campaign folder");
  run_task->group("");
  run_task->add_option("DIR", args->task_dir, "the campaign folder")->required();
  run_task->add_option("INDEX", args->task_index, "the task's index (the array task id)")
      ->required()
      ->check(WholeNumberIn(0, 100000 * 3));
  cmd->require_subcommand(0, 1);
  cmd->callback([args, collect, run_task, slurm_options] {
    if (collect->parsed()) return SetExitCode(CollectCommand(*args));
    if (run_task->parsed()) return SetExitCode(RunTask(*args));
    const bool slurm_given = std::any_of(slurm_options.begin(), slurm_options.end(),
                                         [](const CLI::Option* o) { return o->count() > 0; });
    SetExitCode(RunCampaign(*args, slurm_given));
  });
}

}  // namespace aeroasis::apps
