#pragma once
// One campaign task: one seed of the campaign's scenario flown by one policy, leaving
// DIR/runs/<seed>-<policy>/summary.json (written last, atomically: the task is done when it is
// there) and timing.json, or failed.txt saying why. Both engines run tasks through here: the local
// one on its worker threads, the Slurm one as `aeroasis campaign run-task DIR INDEX` per array
// task (RunTaskOfFolder).
#include <cstddef>
#include <filesystem>
#include <memory>
#include <string_view>

#include "aeroasis/campaign/layout.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/core/run_outcome.hpp"
#include "aeroasis/mission/mission.hpp"
#include "aeroasis/mission/scenario.hpp"

namespace aeroasis::campaign {

// Error: a name that is not a policy (kPolicies).
Result<PlanningPolicy> PolicyNamed(std::string_view name);

// Where the task runs: how its time is accounted (TaskTiming), and what the process shares
// between its tasks.
struct TaskSlot {
  int cores = 1;             // the cores the task holds
  bool own_process = false;  // the process is the task's alone: its CPU time is the task's
  // The campaign scenario's terrain (MakeScenarioTerrain), made once for the process's tasks;
  // none: the task's mission makes it.
  std::shared_ptr<const Terrain> terrain;
};

// Flies `task` (`scenario` is the campaign's, its seed replaced by the task's). An error (the
// mission could not run, a file could not be written) is also recorded in failed.txt.
Result<MissionResult> RunCampaignTask(const Scenario& scenario, const std::filesystem::path& dir,
                                      const CampaignTask& task, const TaskSlot& slot);

// Task `index` of the campaign folder `dir`, in a process of its own (a Slurm array task, which
// holds SLURM_CPUS_PER_TASK cores). A task done already is not flown again. Refused: no campaign
// folder, an index past the end, a scenario that does not load or is not the campaign's (recorded
// in failed.txt); failed part-way: the mission failed.
RunOutcome RunTaskOfFolder(const std::filesystem::path& dir, std::size_t index);

}  // namespace aeroasis::campaign
