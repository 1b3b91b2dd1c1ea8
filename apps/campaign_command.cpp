// `aeroasis campaign`: Monte Carlo over wind realisations, each seed flown by the continuous,
// static and oracle policies (campaign/include/aeroasis/campaign/campaign.hpp); `campaign collect`
// merges a folder's task summaries, `campaign run-task` is what each Slurm array task runs.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <memory>

#include "aeroasis/campaign/campaign.hpp"
#include "aeroasis/campaign/task.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

struct CampaignArgs {
  campaign::CampaignRunOptions run;
  std::string engine = "local";
  bool no_wait = false;
  std::string collect_dir;
  std::string task_dir;
  std::size_t task_index = 0;
};

// The options that only one engine reads are refused with the other.
bool EngineOptionsFit(const CampaignArgs& args, bool slurm_options_given) {
  if (args.engine == "slurm" && args.run.jobs != 0) {
    spdlog::error("--jobs is for --engine local (a Slurm array runs as many tasks as it is given)");
    return false;
  }
  if (args.engine == "local" && slurm_options_given) {
    spdlog::error(
        "--partition, --account, --time-limit, --cpus-per-task, --mem-mb, --max-parallel, "
        "--sbatch-arg, --poll-interval and --no-wait are for --engine slurm");
    return false;
  }
  return true;
}

}  // namespace

void RegisterCampaignCommand(CLI::App& app) {
  auto args = std::make_shared<CampaignArgs>();
  CLI::App* cmd = app.add_subcommand(
      "campaign", "Monte Carlo over wind realisations: continuous vs static vs oracle planning");
  cmd->add_option("--scenario", args->run.scenario,
                  "embedded scenario name or a scenario YAML file")
      ->capture_default_str();
  cmd->add_option("--runs", args->run.runs, "seeds to fly (each by all three policies)")
      ->check(WholeNumberIn(1, 100000))
      ->capture_default_str();
  cmd->add_option("--out", args->run.out_dir,
                  "campaign folder (default: out/campaign-<scenario>); a campaign run again "
                  "into its folder runs only the tasks not done");
  cmd->add_option("--engine", args->engine, "where the missions run: local (this machine) or slurm")
      ->check(CLI::IsMember({"local", "slurm"}))
      ->capture_default_str();
  cmd->add_option("--jobs", args->run.jobs, "local: parallel missions (0, the default: all cores)")
      ->check(WholeNumberIn(0, 1024));
  std::vector<CLI::Option*> slurm_options = {
      cmd->add_option("--partition", args->run.slurm.partition, "slurm: the partition (sbatch -p)"),
      cmd->add_option("--account", args->run.slurm.account,
                      "slurm: the account to charge (sbatch -A)"),
      cmd->add_option("--time-limit", args->run.slurm.time_limit,
                      "slurm: each array task's time limit (sbatch --time: minutes, H:M:S, D-H)"),
      cmd->add_option("--cpus-per-task", args->run.slurm.cpus_per_task,
                      "slurm: cores per array task (default 1)")
          ->check(WholeNumberIn(1, 1024)),
      cmd->add_option("--mem-mb", args->run.slurm.mem_mb, "slurm: memory per array task, MB")
          ->check(WholeNumberIn(1, 16777216)),
      cmd->add_option("--max-parallel", args->run.slurm.max_parallel,
                      "slurm: array tasks running at once (default: no limit)")
          ->check(WholeNumberIn(1, 100000)),
      cmd->add_option("--sbatch-arg", args->run.slurm.extra_args,
                      "slurm: a further sbatch option for the job array (repeatable), e.g. "
                      "--sbatch-arg=--qos=long")
          ->allow_extra_args(false),
      cmd->add_option("--poll-interval", args->run.slurm.poll_interval_s,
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
    if (collect->parsed()) return SetExitCode(campaign::CollectCampaignFolder(args->collect_dir));
    if (run_task->parsed()) {
      return SetExitCode(campaign::RunTaskOfFolder(args->task_dir, args->task_index));
    }
    const bool slurm_given = std::any_of(slurm_options.begin(), slurm_options.end(),
                                         [](const CLI::Option* o) { return o->count() > 0; });
    if (!EngineOptionsFit(*args, slurm_given)) return SetExitCode(2);
    args->run.engine = args->engine == "slurm" ? campaign::CampaignEngine::kSlurm
                                               : campaign::CampaignEngine::kLocal;
    args->run.wait = !args->no_wait;
    SetExitCode(campaign::RunCampaign(args->run));
  });
}

}  // namespace aeroasis::apps
