#include "aeroasis/campaign/layout.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <unistd.h>

#include <cassert>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_fields.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/read_file.hpp"

namespace aeroasis::campaign {
namespace {

namespace fs = std::filesystem;

// A field of a campaign file, as its errors name it: "<file>: <key>".
std::string Named(const fs::path& path, const char* key) {
  return fmt::format("{}: {}", path.string(), key);
}

constexpr int kMaxRuns = 100000;
constexpr const char* kLockName = "campaign.lock";

}  // namespace

Status CampaignSpec::Validate() const {
  if (scenario.empty()) return Fail("campaign: scenario: expected a name or a file path");
  if (scenario_name.empty()) return Fail("campaign: scenario_name: expected the scenario's name");
  if (runs < 1 || runs > kMaxRuns) {
    return Fail(
        fmt::format("campaign: runs: expected a whole number in [1, {}], got {}", kMaxRuns, runs));
  }
  if (first_seed > std::numeric_limits<std::uint64_t>::max() - static_cast<std::uint64_t>(runs)) {
    return Fail(
        fmt::format("campaign: seeds from {} for {} runs go past 2^64-1", first_seed, runs));
  }
  return Ok();
}

std::string CampaignTask::Id() const { return fmt::format("{}-{}", seed, policy); }

std::vector<CampaignTask> Tasks(const CampaignSpec& spec) {
  std::vector<CampaignTask> tasks;
  tasks.reserve(static_cast<std::size_t>(std::max(0, spec.runs)) * kPolicies.size());
  for (int run = 0; run < spec.runs; ++run) {
    for (std::string_view policy : kPolicies) {
      tasks.push_back(
          {tasks.size(), spec.first_seed + static_cast<std::uint64_t>(run), std::string(policy)});
    }
  }
  return tasks;
}

Result<CampaignTask> TaskAt(const CampaignSpec& spec, std::size_t index) {
  const std::size_t count = static_cast<std::size_t>(spec.runs) * kPolicies.size();
  if (index >= count) {
    return Fail(
        fmt::format("campaign task {}: expected an index in [0, {}] ({} seeds x {} policies)",
                    index, count - 1, spec.runs, kPolicies.size()));
  }
  const std::size_t run = index / kPolicies.size();
  return CampaignTask{index, spec.first_seed + run,
                      std::string(kPolicies[index % kPolicies.size()])};
}

fs::path SpecPath(const fs::path& dir) { return dir / "campaign_spec.json"; }
fs::path RunDir(const fs::path& dir, const CampaignTask& task) { return dir / "runs" / task.Id(); }
fs::path SummaryPath(const fs::path& dir, const CampaignTask& task) {
  return RunDir(dir, task) / "summary.json";
}
fs::path TimingPath(const fs::path& dir, const CampaignTask& task) {
  return RunDir(dir, task) / "timing.json";
}
fs::path FailurePath(const fs::path& dir, const CampaignTask& task) {
  return RunDir(dir, task) / "failed.txt";
}

Result<CampaignSpec> ReadSpec(const fs::path& dir) {
  const fs::path path = SpecPath(dir);
  auto j = ReadJsonObjectFile(path);
  if (!j) return tl::unexpected(j.error());
  CampaignSpec spec;
  auto scenario = JsonStringField(*j, "scenario", Named(path, "scenario"));
  auto name = JsonStringField(*j, "scenario_name", Named(path, "scenario_name"));
  auto first_seed = JsonUnsignedField(*j, "first_seed", Named(path, "first_seed"));
  auto runs = JsonUnsignedField(*j, "runs", Named(path, "runs"));
  for (const Error* e :
       {scenario ? nullptr : &scenario.error(), name ? nullptr : &name.error(),
        first_seed ? nullptr : &first_seed.error(), runs ? nullptr : &runs.error()}) {
    if (e) return tl::unexpected(*e);
  }
  spec.scenario = *scenario;
  spec.scenario_name = *name;
  spec.first_seed = *first_seed;
  spec.runs = static_cast<int>(std::min<std::uint64_t>(*runs, kMaxRuns + 1));
  if (auto s = spec.Validate(); !s) {
    return Fail(fmt::format("{}: {}", path.string(), s.error().message));
  }
  return spec;
}

Result<TaskSummary> ReadTaskSummary(const fs::path& path, const CampaignSpec& spec,
                                    const CampaignTask& task) {
  auto j = ReadJsonObjectFile(path);
  if (!j) return tl::unexpected(j.error());
  auto scenario = JsonStringField(*j, "scenario", Named(path, "scenario"));
  if (!scenario) return tl::unexpected(scenario.error());
  if (*scenario != spec.scenario_name) {
    return Fail(fmt::format("{}: scenario: expected {} (the campaign's), got {}", path.string(),
                            spec.scenario_name, *scenario));
  }
  auto seed = JsonUnsignedField(*j, "seed", Named(path, "seed"));
  if (!seed) return tl::unexpected(seed.error());
  if (*seed != task.seed) {
    return Fail(fmt::format("{}: seed: expected {}, got {}", path.string(), task.seed, *seed));
  }
  auto policy = JsonStringField(*j, "policy", Named(path, "policy"));
  if (!policy) return tl::unexpected(policy.error());
  if (*policy != task.policy) {
    return Fail(
        fmt::format("{}: policy: expected {}, got {}", path.string(), task.policy, *policy));
  }
  auto value = JsonFiniteField(*j, "science_value", Named(path, "science_value"));
  if (!value) return tl::unexpected(value.error());
  auto goals = JsonUnsignedField(*j, "goals_achieved", Named(path, "goals_achieved"));
  if (!goals) return tl::unexpected(goals.error());
  auto violations = JsonUnsignedField(*j, "reserve_violations", Named(path, "reserve_violations"));
  if (!violations) return tl::unexpected(violations.error());
  if (*violations > 1) {
    return Fail(
        fmt::format("{}: reserve_violations: expected 0 or 1, got {}", path.string(), *violations));
  }
  return TaskSummary{task.seed, task.policy, *value, static_cast<int>(*goals),
                     static_cast<int>(*violations)};
}

Status WriteTaskTiming(const fs::path& dir, const CampaignTask& task, const TaskTiming& timing) {
  nlohmann::json j = {{"wall_s", timing.wall_s}, {"cores", timing.cores}, {"cpu_s", nullptr}};
  if (timing.cpu_s) j["cpu_s"] = *timing.cpu_s;
  return WriteFileAtomically(TimingPath(dir, task).string(), JsonText(j, 2) + "\n");
}

Result<TaskTiming> ReadTaskTiming(const fs::path& path) {
  auto j = ReadJsonObjectFile(path);
  if (!j) return tl::unexpected(j.error());
  auto wall = JsonFiniteField(*j, "wall_s", Named(path, "wall_s"));
  if (!wall) return tl::unexpected(wall.error());
  auto cores = JsonUnsignedField(*j, "cores", Named(path, "cores"));
  if (!cores) return tl::unexpected(cores.error());
  TaskTiming t{*wall, static_cast<int>(std::min<std::uint64_t>(*cores, 1 << 20)), std::nullopt};
  if (j->contains("cpu_s") && !(*j)["cpu_s"].is_null()) {
    auto cpu = JsonFiniteField(*j, "cpu_s", Named(path, "cpu_s"));
    if (!cpu) return tl::unexpected(cpu.error());
    t.cpu_s = *cpu;
  }
  return t;
}

Status WriteTaskFailure(const fs::path& dir, const CampaignTask& task, std::string_view reason) {
  std::error_code ec;
  fs::create_directories(RunDir(dir, task), ec);
  if (ec) {
    return Fail(fmt::format("{}: cannot create the run folder: {}", RunDir(dir, task).string(),
                            ec.message()));
  }
  return WriteFileAtomically(FailurePath(dir, task).string(), std::string(reason) + "\n");
}

std::vector<TaskStatus> ScanTasks(const fs::path& dir, const CampaignSpec& spec) {
  std::vector<TaskStatus> out;
  for (CampaignTask& task : Tasks(spec)) {
    TaskStatus status{std::move(task), TaskState::kMissing, "", std::nullopt};
    std::error_code ec;
    if (fs::exists(SummaryPath(dir, status.task), ec)) {
      auto summary = ReadTaskSummary(SummaryPath(dir, status.task), spec, status.task);
      if (summary) {
        status.state = TaskState::kDone;
        status.summary = *summary;
      } else {
        status.state = TaskState::kFailed;
        status.reason = summary.error().message;
      }
    } else if (fs::exists(FailurePath(dir, status.task), ec)) {
      status.state = TaskState::kFailed;
      auto text = ReadWholeFile(FailurePath(dir, status.task).string());
      status.reason = text ? *text : text.error().message;
      while (!status.reason.empty() && status.reason.back() == '\n') status.reason.pop_back();
    }
    out.push_back(std::move(status));
  }
  return out;
}

Result<int> CampaignFolder::Lock(const fs::path& dir) {
  const std::string path = (dir / kLockName).string();
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    return Fail(fmt::format("{}: cannot open the lock file: {}", path, std::strerror(errno)));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return Fail(fmt::format(
        "{}: the campaign folder is in use by another running aeroasis campaign; wait for it or "
        "choose another --out",
        dir.string()));
  }
  return fd;
}

Result<CampaignFolder> CampaignFolder::Open(const fs::path& dir, const CampaignSpec& spec) {
  assert(spec.Validate());
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    return Fail(
        fmt::format("{}: cannot create the campaign folder: {}", dir.string(), ec.message()));
  if (!fs::exists(SpecPath(dir), ec)) {
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      if (entry.path().filename() == kLockName) continue;
      return Fail(fmt::format(
          "{}: the folder holds other things (\"{}\") and is not a campaign folder (no {}): "
          "refusing to write into it; choose an empty or new --out",
          dir.string(), entry.path().filename().string(), SpecPath(dir).filename().string()));
    }
    if (ec) return Fail(fmt::format("{}: cannot list the folder: {}", dir.string(), ec.message()));
  }
  auto fd = Lock(dir);
  if (!fd) return tl::unexpected(fd.error());
  CampaignFolder folder(dir, spec, *fd);
  if (fs::exists(SpecPath(dir), ec)) {
    auto held = ReadSpec(dir);
    if (!held) return tl::unexpected(held.error());
    if (held->scenario != spec.scenario || held->scenario_name != spec.scenario_name ||
        held->first_seed != spec.first_seed) {
      return Fail(fmt::format(
          "{}: the folder holds another campaign ({} from seed {}; this one is {} from seed {}): "
          "choose another --out",
          dir.string(), held->scenario, held->first_seed, spec.scenario, spec.first_seed));
    }
  }
  const nlohmann::json j = {{"scenario", spec.scenario},
                            {"scenario_name", spec.scenario_name},
                            {"first_seed", spec.first_seed},
                            {"runs", spec.runs}};
  if (auto s = WriteFileAtomically(SpecPath(dir).string(), JsonText(j, 2) + "\n"); !s) {
    return tl::unexpected(s.error());
  }
  return folder;
}

Result<CampaignFolder> CampaignFolder::OpenExisting(const fs::path& dir) {
  auto spec = ReadSpec(dir);
  if (!spec) return tl::unexpected(spec.error());
  auto fd = Lock(dir);
  if (!fd) return tl::unexpected(fd.error());
  return CampaignFolder(dir, *spec, *fd);
}

CampaignFolder::CampaignFolder(CampaignFolder&& other) noexcept
    : dir_(std::move(other.dir_)), spec_(std::move(other.spec_)), lock_fd_(other.lock_fd_) {
  other.lock_fd_ = -1;
}

CampaignFolder& CampaignFolder::operator=(CampaignFolder&& other) noexcept {
  if (this != &other) {
    if (lock_fd_ >= 0) ::close(lock_fd_);
    dir_ = std::move(other.dir_);
    spec_ = std::move(other.spec_);
    lock_fd_ = other.lock_fd_;
    other.lock_fd_ = -1;
  }
  return *this;
}

CampaignFolder::~CampaignFolder() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

}  // namespace aeroasis::campaign
