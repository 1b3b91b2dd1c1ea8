#include "aeroasis/campaign/slurm.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <regex>

namespace aeroasis::campaign {
namespace {

// A value that goes on an #SBATCH line: one line, no quotes (sbatch reads the line itself).
Status CheckDirectiveValue(std::string_view source, const char* field, const std::string& value) {
  for (char c : value) {
    if (c == '\n' || c == '\r' || c == '"' || c == '\'' || c == '#' ||
        std::isspace(static_cast<unsigned char>(c))) {
      return Fail(fmt::format("{}.{}: expected one word without spaces, quotes or '#', got '{}'",
                              source, field, value));
    }
  }
  return Ok();
}

}  // namespace

const ParameterTable<SlurmOptions>& SlurmOptions::Parameters() {
  static const ParameterTable<SlurmOptions> table({
      {"partition", &SlurmOptions::partition, {}, "", "sbatch --partition; empty: the cluster's"},
      {"account", &SlurmOptions::account, {}, "", "sbatch --account; empty: the user's"},
      {"time_limit",
       &SlurmOptions::time_limit,
       {},
       "",
       "sbatch --time per array task (\"30\", \"1:00:00\", \"1-0\"); empty: the partition's"},
      {"cpus_per_task", &SlurmOptions::cpus_per_task, ParameterRange::Closed(1, 1024), "",
       "sbatch --cpus-per-task (a mission runs analysis beside the flight loop)"},
      {"mem_mb", &SlurmOptions::mem_mb, ParameterRange::Closed(0, 16777216), "MB",
       "sbatch --mem per task; 0: the partition's default"},
      {"max_parallel", &SlurmOptions::max_parallel, ParameterRange::Closed(0, 100000), "",
       "array tasks running at once (the array's %N); 0: no limit"},
      {"poll_interval_s", &SlurmOptions::poll_interval_s, ParameterRange::Closed(1, 600), "s",
       "between looks at squeue and the run folders"},
  });
  return table;
}

Status SlurmOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  if (auto s = CheckDirectiveValue(source, "partition", partition); !s) return s;
  if (auto s = CheckDirectiveValue(source, "account", account); !s) return s;
  // Slurm's forms: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S.
  static const std::regex kTime(
      R"(^(\d+|\d+:\d+|\d+:\d+:\d+|\d+-\d+|\d+-\d+:\d+|\d+-\d+:\d+:\d+)$)");
  if (!time_limit.empty() && !std::regex_match(time_limit, kTime)) {
    return Fail(
        fmt::format("{}.time_limit: expected minutes, M:S, H:M:S, D-H, D-H:M or D-H:M:S, got '{}'",
                    source, time_limit));
  }
  for (const std::string& arg : extra_args) {
    if (arg.rfind("--", 0) != 0 || arg.find_first_of("\n\r") != std::string::npos) {
      return Fail(fmt::format(
          "{}.extra_args: expected one sbatch option starting with --, got '{}'", source, arg));
    }
  }
  return Ok();
}

std::string ArrayIndexList(std::vector<std::size_t> indices) {
  std::sort(indices.begin(), indices.end());
  indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
  std::string out;
  for (std::size_t i = 0; i < indices.size();) {
    std::size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += j == i ? fmt::format("{}", indices[i]) : fmt::format("{}-{}", indices[i], indices[j]);
    i = j + 1;
  }
  return out;
}

std::string ShellQuote(std::string_view text) {
  std::string out = "'";
  for (char c : text) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string ArrayTaskLogPath(const std::string& dir, std::size_t index) {
  return fmt::format("{}/slurm/logs/task-{}.log", dir, index);
}

std::string SbatchScript(const SlurmOptions& options, std::string_view job_name,
                         const std::string& binary, const std::string& dir,
                         const std::vector<std::size_t>& indices) {
  std::string array = ArrayIndexList(indices);
  if (options.max_parallel > 0) array += fmt::format("%{}", options.max_parallel);
  std::string s = "#!/bin/sh\n";
  s += "# aeroasis campaign: one array task per campaign task still to run; the array index is\n";
  s += "# the task's index in DIR/campaign_spec.json's task list (seed-major, three policies).\n";
  s += fmt::format("#SBATCH --job-name={}\n", job_name);
  s += fmt::format("#SBATCH --array={}\n", array);
  s += fmt::format("#SBATCH --output={}/slurm/logs/task-%a.log\n", dir);
  s += fmt::format("#SBATCH --cpus-per-task={}\n", options.cpus_per_task);
  s += "#SBATCH --ntasks=1\n";
  if (!options.partition.empty()) s += fmt::format("#SBATCH --partition={}\n", options.partition);
  if (!options.account.empty()) s += fmt::format("#SBATCH --account={}\n", options.account);
  if (!options.time_limit.empty()) s += fmt::format("#SBATCH --time={}\n", options.time_limit);
  if (options.mem_mb > 0) s += fmt::format("#SBATCH --mem={}M\n", options.mem_mb);
  for (const std::string& arg : options.extra_args) s += fmt::format("#SBATCH {}\n", arg);
  s += fmt::format("exec {} campaign run-task {} \"$SLURM_ARRAY_TASK_ID\"\n", ShellQuote(binary),
                   ShellQuote(dir));
  return s;
}

Result<std::string> ParseSbatchJobId(std::string_view output) {
  std::string_view text = output;
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back())))
    text.remove_suffix(1);
  const std::string_view id = text.substr(0, text.find(';'));
  if (id.empty() || !std::all_of(id.begin(), id.end(), [](char c) {
        return std::isdigit(static_cast<unsigned char>(c));
      })) {
    return Fail(fmt::format("sbatch: expected a job id, got '{}'", output));
  }
  return std::string(id);
}

QueueCounts ParseSqueueStates(std::string_view output) {
  QueueCounts counts;
  std::size_t pos = 0;
  while (pos < output.size()) {
    std::size_t end = output.find('\n', pos);
    if (end == std::string_view::npos) end = output.size();
    std::string_view state = output.substr(pos, end - pos);
    while (!state.empty() && std::isspace(static_cast<unsigned char>(state.back())))
      state.remove_suffix(1);
    while (!state.empty() && std::isspace(static_cast<unsigned char>(state.front())))
      state.remove_prefix(1);
    static constexpr std::string_view kEnded[] = {
        "COMPLETED", "FAILED",    "CANCELLED", "TIMEOUT",  "OUT_OF_MEMORY",
        "NODE_FAIL", "PREEMPTED", "BOOT_FAIL", "DEADLINE", "SPECIAL_EXIT"};
    const bool ended = std::find(std::begin(kEnded), std::end(kEnded), state) != std::end(kEnded);
    if (state == "RUNNING" || state == "COMPLETING") {
      ++counts.running;
    } else if (!state.empty() && !ended) {
      ++counts.pending;  // PENDING, CONFIGURING, REQUEUED, SUSPENDED, ...: not ended
    }
    pos = end + 1;
  }
  return counts;
}

}  // namespace aeroasis::campaign
