#pragma once
// Progress of a long campaign as log lines: tasks done, running and failed out of those this run
// started, with an estimate of the time left from the pace so far. Time is passed in (the
// engine's clock), so the pacing of the lines is testable.
#include <optional>
#include <string>

namespace aeroasis::campaign {

struct ProgressCounts {
  int to_run = 0;  // tasks this run started (the campaign's tasks not done before it)
  int done = 0;
  int running = 0;
  int failed = 0;
};

// "7/12 tasks done, 2 running, 1 failed; 3m20s elapsed, about 2m10s left" (no estimate before
// the first task ends).
std::string ProgressLine(const ProgressCounts& counts, double elapsed_s);

class ProgressReporter {
 public:
  // At most one line per min_interval_s ([1, 3600] s, asserted).
  explicit ProgressReporter(double min_interval_s = 5);
  // A line when the last one is at least min_interval_s old and the counts changed (or it is a
  // minute old: a heartbeat through long tasks), or when `force` (the last one); else none.
  std::optional<std::string> Update(const ProgressCounts& counts, double elapsed_s,
                                    bool force = false);

 private:
  double min_interval_s_;
  std::optional<double> last_line_s_;
  std::optional<ProgressCounts> last_counts_;
};

}  // namespace aeroasis::campaign
