#pragma once
// The Slurm engine's text: the sbatch script of one job array (one array task per campaign task
// still to run, the array index being the task's index in Tasks()), and the parsing of what
// sbatch and squeue print. Running those programs is the caller's (apps/).
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis::campaign {

// Ranges, units and descriptions: Parameters() (slurm.cpp). extra_args is passed through.
struct SlurmOptions {
  std::string partition;
  std::string account;
  std::string time_limit;
  int cpus_per_task = 1;
  int mem_mb = 0;
  int max_parallel = 0;
  std::vector<std::string> extra_args;  // further sbatch options, one a line ("--qos=long")
  double poll_interval_s = 10;
  // Errors name the field: a value with a newline or a quote, a malformed time limit, a number
  // out of range.
  static const ParameterTable<SlurmOptions>& Parameters();
  Status Validate(std::string_view source = "slurm") const;
  std::string Describe() const { return Parameters().Describe(*this); }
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
