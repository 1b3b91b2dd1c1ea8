#pragma once
// The Slurm engine of `aeroasis campaign`: the tasks still to run go to the cluster as one job
// array through sbatch (DIR/slurm/submit.sbatch, the job ids in DIR/slurm/jobs.txt), each array
// task running `aeroasis campaign run-task DIR INDEX` on a compute node; then it follows the job
// through squeue and the run folders until every array task has ended.
#include <vector>

#include "aeroasis/campaign/layout.hpp"
#include "aeroasis/campaign/slurm.hpp"

namespace aeroasis::apps {

// Exit code: 0 submitted (and, with `wait`, every array task ended; a task that failed is in its
// run folder, for the collect step to report); 1 sbatch or squeue failed; 2 an earlier job of
// this campaign still has tasks queued or running (re-submitting would run them twice).
int RunSlurmEngine(const campaign::CampaignFolder& folder,
                   const std::vector<campaign::CampaignTask>& to_run,
                   const campaign::SlurmOptions& options, bool wait);

}  // namespace aeroasis::apps
