#pragma once
// An output folder belongs to one run. A command that writes a folder of outputs (fly, sim,
// replay) claims it first:
//   - a folder that does not exist, or is empty, is made into a run folder;
//   - a folder holding an earlier run's outputs is refused, unless `overwrite`, which empties it
//     first (a clean start: nothing of the old run is mixed with the new);
//   - a folder holding anything else (no marker) is refused even with `overwrite`: it is never
//     deleted;
//   - a folder another process is writing (its lock held) is refused.
// A run folder carries DIR/aeroasis-run.txt, the marker (which command, when, the command line),
// written atomically at the start, and DIR/aeroasis-run.lock, held with flock(2) for the whole run.
#include <string>
#include <string_view>
#include <utility>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

class RunFolder {
 public:
  static constexpr const char* kMarkerName = "aeroasis-run.txt";
  static constexpr const char* kLockName = "aeroasis-run.lock";

  // Claims `dir` for a run of `command` (e.g. "fly"); see above. Errors name the folder and say
  // what is in the way and what to do. `overwrite`: empty a folder of an earlier run first.
  static Result<RunFolder> Claim(const std::string& dir, std::string_view command, bool overwrite);

  RunFolder(RunFolder&& other) noexcept;
  RunFolder& operator=(RunFolder&& other) noexcept;
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;
  ~RunFolder();  // lets the lock go

  const std::string& dir() const { return dir_; }

 private:
  RunFolder(std::string dir, int lock_fd) : dir_(std::move(dir)), lock_fd_(lock_fd) {}
  std::string dir_;
  int lock_fd_ = -1;
};

}  // namespace aeroasis
