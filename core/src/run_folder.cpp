#include "aeroasis/core/run_folder.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <system_error>
#include <utility>
#include <vector>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/time_format.hpp"

namespace aeroasis {

namespace fs = std::filesystem;

namespace {

constexpr const char* kMarkerFirstLine = "aeroasis run folder";

// This process's command line (Linux), each byte outside printable ASCII as \xNN, so the marker
// is plain text whatever the arguments hold.
std::string CommandLine() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  const std::string raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string out;
  for (const char c : raw) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte == 0) {
      out += ' ';
    } else if (byte < 0x20 || byte >= 0x7f || c == '\\') {
      out += fmt::format("\\x{:02x}", byte);
    } else {
      out += c;
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// The marker's "command:" and "started_utc:" lines, for a message about the earlier run.
std::string DescribeEarlierRun(const fs::path& marker) {
  std::ifstream in(marker);
  std::string line, command = "?", started = "?";
  while (std::getline(in, line)) {
    if (line.rfind("command: ", 0) == 0) command = line.substr(9);
    if (line.rfind("started_utc: ", 0) == 0) started = line.substr(13);
  }
  return fmt::format("`{}` started {}", command, started);
}

// Entries of a run folder that are only the claim itself (a claim killed before its marker).
bool IsClaimEntry(const std::string& name) {
  return name == RunFolder::kLockName || name == std::string(RunFolder::kMarkerName) + ".tmp";
}

}  // namespace

Result<RunFolder> RunFolder::Claim(const std::string& dir, std::string_view command,
                                   bool overwrite) {
  const fs::path root(dir);
  std::error_code ec;
  const fs::file_status status = fs::status(root, ec);
  if (status.type() == fs::file_type::not_found) {
    fs::create_directories(root, ec);
    if (ec) return Fail(fmt::format("{}: cannot make the output folder: {}", dir, ec.message()));
  } else if (ec) {
    return Fail(fmt::format("{}: cannot read the output folder: {}", dir, ec.message()));
  } else if (status.type() != fs::file_type::directory) {
    return Fail(fmt::format("{}: expected an output folder, got a file", dir));
  }

  const fs::path marker = root / kMarkerName;
  bool has_marker = false;
  bool has_other = false;
  std::string first_other;
  for (const auto& entry : fs::directory_iterator(root, ec)) {
    const std::string name = entry.path().filename().string();
    if (name == kMarkerName) {
      has_marker = true;
    } else if (!IsClaimEntry(name)) {
      if (!has_other) first_other = name;
      has_other = true;
    }
  }
  if (ec) return Fail(fmt::format("{}: cannot list the output folder: {}", dir, ec.message()));
  if (has_other && !has_marker) {
    return Fail(fmt::format(
        "{}: the output folder holds other things (\"{}\") and is not an aeroasis run folder (no "
        "{}): refusing to write into it{}; choose an empty or new --out (or empty it yourself)",
        dir, first_other, kMarkerName, overwrite ? " or to delete it (--overwrite)" : ""));
  }

  const std::string lock_path = (root / kLockName).string();
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Fail(fmt::format("{}: cannot open the lock file: {}", lock_path, std::strerror(errno)));
  }
  RunFolder folder(dir, fd);
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    return Fail(
        fmt::format("{}: the output folder is in use by another running aeroasis ({}); "
                    "choose another --out",
                    dir, has_marker ? DescribeEarlierRun(marker) : "a run starting"));
  }
  if (has_marker && has_other) {
    if (!overwrite) {
      return Fail(fmt::format(
          "{}: the output folder holds the outputs of an earlier run ({}, see {}); pass "
          "--overwrite to replace them, or choose another --out",
          dir, DescribeEarlierRun(marker), marker.string()));
    }
    // The marker goes last (replaced below), so a kill part-way leaves a folder still marked.
    for (const auto& entry : fs::directory_iterator(root, ec)) {
      const std::string name = entry.path().filename().string();
      if (name == kMarkerName || name == kLockName) continue;
      fs::remove_all(entry.path(), ec);
      if (ec) {
        return Fail(fmt::format("{}: cannot remove the earlier run's output: {}",
                                entry.path().string(), ec.message()));
      }
    }
    if (ec) return Fail(fmt::format("{}: cannot list the output folder: {}", dir, ec.message()));
  }

  const double now_s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const std::string text =
      fmt::format("{}\ncommand: {}\nstarted_utc: {}\npid: {}\ncommand_line: {}\n", kMarkerFirstLine,
                  command, FormatIso8601Utc(now_s), ::getpid(), CommandLine());
  if (auto s = WriteFileAtomically(marker.string(), text); !s) return tl::unexpected(s.error());
  return folder;
}

RunFolder::RunFolder(RunFolder&& other) noexcept
    : dir_(std::move(other.dir_)), lock_fd_(std::exchange(other.lock_fd_, -1)) {}

RunFolder& RunFolder::operator=(RunFolder&& other) noexcept {
  if (this != &other) {
    if (lock_fd_ >= 0) ::close(lock_fd_);
    dir_ = std::move(other.dir_);
    lock_fd_ = std::exchange(other.lock_fd_, -1);
  }
  return *this;
}

RunFolder::~RunFolder() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

}  // namespace aeroasis
