#pragma once
// The Slurm engine's text: the sbatch script of one job array (one array task per campaign task
// still to run, the array index being the task's index in Tasks()), and the parsing of what
// sbatch and squeue print. Running those programs is the caller's (apps/).
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis::campaign {

struct SlurmOptions {
  std::string partition;   // --partition; empty: the cluster's default
  std::string account;     // --account; empty: the user's default
  std::string time_limit;  // --time per array task, Slurm's format ("30", "1:00:00", "1-0"); empty:
                           // the partition's
  int cpus_per_task =
      1;           // [1, 1024] --cpus-per-task (a mission runs analysis beside the flight loop)
  int mem_mb = 0;  // [0, 16777216] MB --mem per task; 0: the partition's default
  int max_parallel = 0;  // [0, 100000] array tasks running at once (the array's %N); 0: no limit
  std::vector<std::string> extra_args;  // further sbatch options, one a line ("--qos=long")
  double poll_interval_s = 10;          // [1, 600] s between looks at squeue and the run folders
  // Errors name the option: a value with a newline or a quote, a malformed time limit, a number
  // out of range.
  Status Validate() const;
};

// "0-3,7,9-11": sorted indices as Slurm's --array list (ranges for runs of consecutive ones).
std::string ArrayIndexList(std::vector<std::size_t> indices);

// The sbatch script: `binary campaign run-task DIR $SLURM_ARRAY_TASK_ID` per array task, its
// output in DIR/slurm/logs/task-<index>.log. `binary` and `dir` are absolute paths the compute
// nodes can read (a shared filesystem); the options are validated.
std::string SbatchScript(const SlurmOptions& options, std::string_view job_name,
                         const std::string& binary, const std::string& dir,
                         const std::vector<std::size_t>& indices);

// The log of one array task, where the script sends it.
std::string ArrayTaskLogPath(const std::string& dir, std::size_t index);

// The job id from `sbatch --parsable`'s output ("1234" or "1234;cluster"). Error: anything else.
Result<std::string> ParseSbatchJobId(std::string_view output);

// What `squeue -h -r -o %T` printed: the array tasks still queued (PENDING, CONFIGURING, ...)
// and running (RUNNING, COMPLETING); ended states (COMPLETED, FAILED, ...) are not counted.
struct QueueCounts {
  int pending = 0;
  int running = 0;
};
QueueCounts ParseSqueueStates(std::string_view output);

// `text` single-quoted for a POSIX shell.
std::string ShellQuote(std::string_view text);

}  // namespace aeroasis::campaign
