#pragma once
// What a campaign is (a scenario, a range of seeds, the three policies) and where each of its
// tasks leaves its outputs:
//   DIR/campaign_spec.json             the campaign (written once, checked on every re-run)
//   DIR/campaign.lock                  held (flock) by the process running or collecting it
//   DIR/runs/<seed>-<policy>/summary.json  the mission's summary (`aeroasis fly`'s), the task's
//   result DIR/runs/<seed>-<policy>/timing.json   the task's wall and CPU time (kept out of
//   campaign.json) DIR/runs/<seed>-<policy>/failed.txt    why the task failed, when it did
// A task is done when its summary.json exists and parses as that task's summary; every other
// task is run again by the next run of the campaign.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/planning_policy.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis::campaign {

// The policies every seed is flown by, in report order; the ratios compare the first with the
// others (continuous/static, continuous/oracle).
static_assert(kPlanningPolicies.size() == 3, "name every policy below");
inline constexpr std::array<std::string_view, kPlanningPolicies.size()> kPolicies = {
    PlanningPolicyName(kPlanningPolicies[0]), PlanningPolicyName(kPlanningPolicies[1]),
    PlanningPolicyName(kPlanningPolicies[2])};

struct CampaignSpec {
  // How a task loads the scenario: an embedded scenario's name, or an absolute file path (it
  // must be readable where the tasks run: a shared filesystem on a cluster).
  std::string scenario;
  std::string scenario_name;  // the scenario's own `name:`, checked by every task
  std::uint64_t first_seed = 1;
  int runs = 0;  // [1, 100000] seeds: first_seed, first_seed + 1, ...

  // Errors: an empty scenario or name, runs out of range, seeds past 2^64-1.
  Status Validate() const;
};

struct CampaignTask {
  std::size_t index = 0;  // in Tasks(): seed-major, run * kPolicies.size() + policy
  std::uint64_t seed = 0;
  std::string policy;
  std::string Id() const;  // "<seed>-<policy>", the run folder's name
};

std::vector<CampaignTask> Tasks(const CampaignSpec& spec);
// Error: index past the last task.
Result<CampaignTask> TaskAt(const CampaignSpec& spec, std::size_t index);

std::filesystem::path SpecPath(const std::filesystem::path& dir);
std::filesystem::path RunDir(const std::filesystem::path& dir, const CampaignTask& task);
std::filesystem::path SummaryPath(const std::filesystem::path& dir, const CampaignTask& task);
std::filesystem::path TimingPath(const std::filesystem::path& dir, const CampaignTask& task);
std::filesystem::path FailurePath(const std::filesystem::path& dir, const CampaignTask& task);

// Errors name the file and the field.
Result<CampaignSpec> ReadSpec(const std::filesystem::path& dir);

// What a task's summary.json says that the campaign uses.
struct TaskSummary {
  std::uint64_t seed = 0;
  std::string policy;
  double science_value = 0;
  int goals_achieved = 0;
  int reserve_violations = 0;  // 0 or 1
};
// Reads a summary.json and checks it is `task`'s (scenario, seed, policy). Errors name the file
// and the field.
Result<TaskSummary> ReadTaskSummary(const std::filesystem::path& path, const CampaignSpec& spec,
                                    const CampaignTask& task);

// Where a task's wall time went, for missions per core-hour (campaign_timing.json).
struct TaskTiming {
  double wall_s = 0;            // the task, start to end
  int cores = 1;                // the cores it held (a local worker: 1; Slurm: its allocation)
  std::optional<double> cpu_s;  // its process's CPU time, where it had a process of its own
};
Status WriteTaskTiming(const std::filesystem::path& dir, const CampaignTask& task,
                       const TaskTiming& timing);
Result<TaskTiming> ReadTaskTiming(const std::filesystem::path& path);

// Records why a task failed (DIR/runs/<id>/failed.txt), for the report and the next re-run.
Status WriteTaskFailure(const std::filesystem::path& dir, const CampaignTask& task,
                        std::string_view reason);

enum class TaskState {
  kDone,     // summary.json parses as the task's summary
  kFailed,   // failed.txt says why, or summary.json is there but is not the task's
  kMissing,  // not run yet (or still running)
};

struct TaskStatus {
  CampaignTask task;
  TaskState state = TaskState::kMissing;
  std::string reason;                  // kFailed: why (the marker's text or the summary's error)
  std::optional<TaskSummary> summary;  // kDone
};

// The state of every task of `spec` in `dir`, in Tasks() order.
std::vector<TaskStatus> ScanTasks(const std::filesystem::path& dir, const CampaignSpec& spec);

// A campaign folder held for one process: created when new, refused when it holds something
// that is not a campaign, or a different campaign (another scenario or first seed; a different
// number of runs is accepted: the seeds in common are the same tasks), or when another process
// holds it. Open writes the spec; the lock is let go when the object goes.
class CampaignFolder {
 public:
  static Result<CampaignFolder> Open(const std::filesystem::path& dir, const CampaignSpec& spec);
  // An existing campaign folder, with the spec it holds (for `collect`).
  static Result<CampaignFolder> OpenExisting(const std::filesystem::path& dir);

  CampaignFolder(CampaignFolder&& other) noexcept;
  CampaignFolder& operator=(CampaignFolder&& other) noexcept;
  CampaignFolder(const CampaignFolder&) = delete;
  CampaignFolder& operator=(const CampaignFolder&) = delete;
  ~CampaignFolder();

  const std::filesystem::path& dir() const { return dir_; }
  const CampaignSpec& spec() const { return spec_; }

 private:
  CampaignFolder(std::filesystem::path dir, CampaignSpec spec, int lock_fd)
      : dir_(std::move(dir)), spec_(std::move(spec)), lock_fd_(lock_fd) {}
  static Result<int> Lock(const std::filesystem::path& dir);
  std::filesystem::path dir_;
  CampaignSpec spec_;
  int lock_fd_ = -1;
};

}  // namespace aeroasis::campaign
