#pragma once
// Where a campaign's missions run. Both engines run each task through RunCampaignTask (task.hpp)
// and leave the same run folders, so the collect step cannot tell them apart.
//   - local: worker threads on this machine's cores;
//   - slurm: the tasks still to run go to the cluster as one job array through sbatch
//     (DIR/slurm/submit.sbatch, the job ids in DIR/slurm/jobs.txt), each array task running
//     `aeroasis campaign run-task DIR INDEX` on a compute node; then the engine follows the job
//     through squeue and the run folders until every array task has ended.
#include <vector>

#include "aeroasis/campaign/layout.hpp"
#include "aeroasis/campaign/slurm.hpp"
#include "aeroasis/core/run_outcome.hpp"
#include "aeroasis/mission/scenario.hpp"

namespace aeroasis::campaign {

// `workers` threads take the tasks, the continuous runs first. A static or oracle run flies its
// seed's continuous onboard stream, so it waits for that run when a worker is flying it (each was
// taken before any static or oracle run: no wait can block all). A task that fails is recorded in
// its run folder, for the collect step to report.
void RunLocalEngine(const Scenario& scenario, const std::filesystem::path& dir,
                    std::vector<CampaignTask> to_run, int workers);

// Succeeded: submitted (and, with `wait`, every array task ended; a task that failed is in its
// run folder, for the collect step to report); failed part-way: sbatch or squeue failed; refused:
// an earlier job of this campaign still has tasks queued or running (re-submitting would run them
// twice).
RunOutcome RunSlurmEngine(const CampaignFolder& folder, const std::vector<CampaignTask>& to_run,
                          const SlurmOptions& options, bool wait);

}  // namespace aeroasis::campaign
