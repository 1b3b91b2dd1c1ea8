#include "aeroasis/campaign/progress.hpp"

#include <fmt/format.h>

#include <cassert>
#include <cmath>

namespace aeroasis::campaign {
namespace {

constexpr double kHeartbeatS = 60;

std::string Duration(double s) {
  const long total = std::lround(std::max(0.0, s));
  if (total >= 3600) return fmt::format("{}h{:02}m", total / 3600, (total / 60) % 60);
  if (total >= 60) return fmt::format("{}m{:02}s", total / 60, total % 60);
  return fmt::format("{}s", total);
}

bool operator==(const ProgressCounts& a, const ProgressCounts& b) {
  return a.to_run == b.to_run && a.done == b.done && a.running == b.running && a.failed == b.failed;
}

}  // namespace

std::string ProgressLine(const ProgressCounts& c, double elapsed_s) {
  std::string line = fmt::format("{}/{} tasks done, {} running, {} failed; {} elapsed", c.done,
                                 c.to_run, c.running, c.failed, Duration(elapsed_s));
  const int ended = c.done + c.failed;
  const int left = c.to_run - ended;
  if (ended > 0 && left > 0) {
    line += fmt::format(", about {} left", Duration(elapsed_s / ended * left));
  }
  return line;
}

ProgressReporter::ProgressReporter(double min_interval_s) : min_interval_s_(min_interval_s) {
  assert(min_interval_s >= 1 && min_interval_s <= 3600);
}

std::optional<std::string> ProgressReporter::Update(const ProgressCounts& counts, double elapsed_s,
                                                    bool force) {
  if (!force && last_line_s_) {
    const double since = elapsed_s - *last_line_s_;
    const bool changed = !(last_counts_ && *last_counts_ == counts);
    if (since < min_interval_s_ || (!changed && since < kHeartbeatS)) return std::nullopt;
  }
  last_line_s_ = elapsed_s;
  last_counts_ = counts;
  return ProgressLine(counts, elapsed_s);
}

}  // namespace aeroasis::campaign
