#include <fcntl.h>
#include <fmt/format.h>
#include <spawn.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>

#include "aeroasis/campaign/engines.hpp"
#include "aeroasis/campaign/progress.hpp"
#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/read_file.hpp"

extern char** environ;

namespace aeroasis::campaign {
namespace {

namespace fs = std::filesystem;

struct ProgramRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

// Runs a program found on PATH (no shell: nothing is re-parsed) and reads what it prints.
Result<ProgramRun> RunProgram(const std::vector<std::string>& argv) {
  int pipe_fd[2];
  if (::pipe2(pipe_fd, O_CLOEXEC) != 0) {
    return Fail(fmt::format("{}: cannot make a pipe: {}", argv[0], std::strerror(errno)));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fd[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, pipe_fd[1], STDERR_FILENO);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fd[1]);
  if (spawned != 0) {
    ::close(pipe_fd[0]);
    return Fail(fmt::format("{}: cannot run it ({}): is Slurm installed and on PATH?", argv[0],
                            std::strerror(spawned)));
  }
  ProgramRun run;
  char buf[4096];
  for (ssize_t n; (n = ::read(pipe_fd[0], buf, sizeof buf)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    run.output.append(buf, static_cast<std::size_t>(n));
  }
  ::close(pipe_fd[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return run;
}

std::string Trimmed(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

// The array tasks of `job_id` not ended yet. A job squeue no longer knows has ended.
Result<QueueCounts> QueryJob(const std::string& job_id) {
  auto run = RunProgram({"squeue", "-h", "-r", "-j", job_id, "-o", "%T"});
  if (!run) return tl::unexpected(run.error());
  if (run->exit_code != 0) {
    if (run->output.find("Invalid job id") != std::string::npos) return QueueCounts{};
    return Fail(
        fmt::format("squeue -j {}: exit {}: {}", job_id, run->exit_code, Trimmed(run->output)));
  }
  return ParseSqueueStates(run->output);
}

fs::path JobsPath(const fs::path& dir) { return dir / "slurm" / "jobs.txt"; }

std::vector<std::string> EarlierJobs(const fs::path& dir) {
  std::vector<std::string> ids;
  std::error_code ec;
  if (!fs::exists(JobsPath(dir), ec)) return ids;
  auto text = ReadWholeFile(JobsPath(dir).string());
  if (!text) return ids;
  std::size_t pos = 0;
  while (pos < text->size()) {
    std::size_t end = text->find('\n', pos);
    if (end == std::string::npos) end = text->size();
    if (end > pos) ids.push_back(text->substr(pos, end - pos));
    pos = end + 1;
  }
  return ids;
}

}  // namespace

RunOutcome RunSlurmEngine(const CampaignFolder& folder, const std::vector<CampaignTask>& to_run,
                          const SlurmOptions& options, bool wait) {
  const fs::path dir = fs::absolute(folder.dir()).lexically_normal();
  std::vector<std::string> jobs = EarlierJobs(dir);
  for (const std::string& id : jobs) {
    auto counts = QueryJob(id);
    if (!counts) {
      spdlog::error("{}", counts.error().message);
      return RunOutcome::kFailedPartWay;
    }
    if (counts->pending + counts->running > 0) {
      spdlog::error(
          "{}: job {} of this campaign still has {} array tasks queued and {} running: wait for "
          "it (or scancel {}) before submitting again",
          dir.string(), id, counts->pending, counts->running, id);
      return RunOutcome::kRefusedInput;
    }
  }
  if (to_run.empty()) return RunOutcome::kSucceeded;

  std::error_code ec;
  fs::create_directories(dir / "slurm" / "logs", ec);
  if (ec) {
    spdlog::error("{}: cannot create the folder: {}", (dir / "slurm" / "logs").string(),
                  ec.message());
    return RunOutcome::kFailedPartWay;
  }
  std::vector<std::size_t> indices;
  for (const CampaignTask& task : to_run) {
    indices.push_back(task.index);
    // A failure of an earlier try would read as this try's until the task starts.
    fs::remove(FailurePath(dir, task), ec);
  }
  const fs::path binary = fs::read_symlink("/proc/self/exe", ec);
  if (ec) {
    spdlog::error("/proc/self/exe: cannot find the aeroasis binary: {}", ec.message());
    return RunOutcome::kFailedPartWay;
  }
  const std::string script_path = (dir / "slurm" / "submit.sbatch").string();
  const std::string script =
      SbatchScript(options, fmt::format("aeroasis-{}", folder.spec().scenario_name),
                   binary.string(), dir.string(), indices);
  if (auto w = WriteFileAtomically(script_path, script); !w) {
    spdlog::error("{}", w.error().message);
    return RunOutcome::kFailedPartWay;
  }
  auto submitted = RunProgram({"sbatch", "--parsable", script_path});
  if (!submitted) {
    spdlog::error("{}", submitted.error().message);
    return RunOutcome::kFailedPartWay;
  }
  if (submitted->exit_code != 0) {
    spdlog::error("sbatch {}: exit {}: {}", script_path, submitted->exit_code,
                  Trimmed(submitted->output));
    return RunOutcome::kFailedPartWay;
  }
  auto job_id = ParseSbatchJobId(submitted->output);
  if (!job_id) {
    spdlog::error("{}", job_id.error().message);
    return RunOutcome::kFailedPartWay;
  }
  jobs.push_back(*job_id);
  std::string jobs_text;
  for (const std::string& id : jobs) jobs_text += id + "\n";
  if (auto w = WriteFileAtomically(JobsPath(dir).string(), jobs_text); !w) {
    spdlog::error("{}", w.error().message);
    return RunOutcome::kFailedPartWay;
  }
  spdlog::info("submitted job array {} ({} array tasks, --array={}): {}", *job_id, to_run.size(),
               ArrayIndexList(indices), script_path);
  if (!wait) {
    spdlog::info("not waiting (--no-wait): when it has ended, run aeroasis campaign collect {}",
                 dir.string());
    return RunOutcome::kSucceeded;
  }

  const auto start = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  ProgressReporter progress;
  int query_failures = 0;
  constexpr int kMaxQueryFailures = 5;  // squeue failing this many polls in a row ends the wait
  ProgressCounts counts{static_cast<int>(to_run.size()), 0, 0, 0};
  while (true) {
    auto queue = QueryJob(*job_id);
    if (!queue) {
      if (++query_failures >= kMaxQueryFailures) {
        spdlog::error("{} (the job's tasks may still run: aeroasis campaign collect {} later)",
                      queue.error().message, dir.string());
        return RunOutcome::kFailedPartWay;
      }
      spdlog::warn("{}", queue.error().message);
    } else {
      query_failures = 0;
    }
    counts.done = counts.failed = 0;
    for (const TaskStatus& s : ScanTasks(dir, folder.spec())) {
      if (std::find(indices.begin(), indices.end(), s.task.index) == indices.end()) continue;
      if (s.state == TaskState::kDone) ++counts.done;
      if (s.state == TaskState::kFailed) ++counts.failed;
    }
    const bool ended = queue && queue->pending + queue->running == 0;
    counts.running = queue ? queue->running : counts.running;
    if (auto line = progress.Update(counts, elapsed(), ended)) spdlog::info("{}", *line);
    if (ended) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(options.poll_interval_s));
  }
  // An array task that ended without a word (killed at its time limit, out of memory, its node
  // lost) is marked failed here, pointing at its log -- after one more poll interval, as a shared
  // filesystem may show a node's last write late.
  const auto missing = [&] {
    std::vector<TaskStatus> out;
    for (TaskStatus& s : ScanTasks(dir, folder.spec())) {
      if (s.state == TaskState::kMissing &&
          std::find(indices.begin(), indices.end(), s.task.index) != indices.end()) {
        out.push_back(std::move(s));
      }
    }
    return out;
  };
  if (missing().empty()) return RunOutcome::kSucceeded;
  std::this_thread::sleep_for(std::chrono::duration<double>(options.poll_interval_s));
  for (const TaskStatus& s : missing()) {
    const std::string reason = fmt::format(
        "array task {}_{} ended without a summary (killed? its time limit?); its log: {}", *job_id,
        s.task.index, ArrayTaskLogPath(dir.string(), s.task.index));
    if (auto w = WriteTaskFailure(dir, s.task, reason); !w) {
      spdlog::error("{}", w.error().message);
    }
  }
  return RunOutcome::kSucceeded;
}

}  // namespace aeroasis::campaign
