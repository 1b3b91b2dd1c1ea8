#pragma once
// A campaign's results merged from its tasks' summaries: per policy the science value's mean,
// p10 and p90 and the goals achieved, and the ratios of the continuous planner's mean science
// value to the static and oracle plans' with bootstrap confidence intervals. The same summaries
// give the same bytes, whichever engine ran the tasks and in whatever order they finished:
// nothing measured on the clock goes into campaign.json (it goes to campaign_timing.json).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/campaign/layout.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis::campaign {

// The percentile bootstrap of a ratio of means, paired by seed (each resample draws seeds, and
// every policy's value of a drawn seed comes with it: the policies flew the same weather).
struct BootstrapOptions {
  // Ranges, units and descriptions: Parameters() (results.cpp).
  int resamples = 2000;
  double confidence = 0.95;
  std::uint64_t seed = 1;
  static const ParameterTable<BootstrapOptions>& Parameters();
  Status Validate(std::string_view source = "bootstrap") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

struct PolicyResult {
  std::string policy;
  std::vector<double> science_value;  // one per seed, in seed order
  std::vector<int> goals_achieved;    // one per seed, in seed order
  // Runs whose true state of charge went below the energy reserve (summary.json's
  // reserve_violations): 0 is the requirement, for every policy.
  int reserve_violations = 0;
  double mean = 0;
  double p10 = 0;
  double p90 = 0;
  double goals_mean = 0;
};

struct RatioEstimate {
  std::string numerator;    // a policy
  std::string denominator;  // a policy
  // mean(numerator) / mean(denominator) over all seeds; none when the denominator's mean is 0.
  std::optional<double> ratio;
  std::optional<double> ci_low;  // the interval; none when no resample had a ratio
  std::optional<double> ci_high;
  int undefined_resamples = 0;  // resamples whose denominator mean was 0, left out
};

struct CampaignResults {
  CampaignSpec spec;
  std::vector<std::uint64_t> seeds;
  std::vector<PolicyResult> policies;  // in kPolicies order
  std::vector<RatioEstimate> ratios;   // continuous/static, continuous/oracle
  BootstrapOptions bootstrap;
};

// The ratio of means of two paired samples (same size, non-empty) with its bootstrap interval.
RatioEstimate BootstrapRatioOfMeans(const std::vector<double>& numerator,
                                    const std::vector<double>& denominator,
                                    const BootstrapOptions& options);

// Merges one summary per task of `spec` (any order). Errors: a task without a summary or with
// two, a summary of no task of the campaign.
Result<CampaignResults> MergeSummaries(const CampaignSpec& spec,
                                       const std::vector<TaskSummary>& summaries,
                                       const BootstrapOptions& options);

// campaign.json's text: {"scenario", "runs", "first_seed", "policies": {name: {"mean", "p10",
// "p90", "goals_mean"}}, "ratios": {"continuous/static": {"ratio", "ci_low", "ci_high",
// "undefined_resamples"}, ...}, "bootstrap": {"resamples", "confidence", "seed"}}.
std::string CampaignJsonText(const CampaignResults& results);
// campaign.html: the per-policy distributions (empirical CDFs, values by seed), the statistics
// table and the ratios with their intervals.
std::string CampaignHtml(const CampaignResults& results);
// The console table (one line per policy, % of oracle, then the ratios).
std::string PolicyTable(const CampaignResults& results);

// Missions per core-hour from the tasks' own timing: tasks / (sum of wall x cores held) and,
// where every task had a process of its own, tasks / (sum of CPU time).
struct CampaignTiming {
  int tasks = 0;
  double task_wall_s = 0;
  double core_s = 0;
  std::optional<double> cpu_s;
  double missions_per_core_hour = 0;
  std::optional<double> missions_per_cpu_hour;
};
CampaignTiming SummariseTiming(const std::vector<TaskTiming>& timings);
std::string CampaignTimingJsonText(const CampaignTiming& timing);

struct CollectOutcome {
  std::vector<TaskStatus> not_done;  // failed or missing tasks; empty when collected
  std::optional<CampaignResults> results;
  std::optional<CampaignTiming> timing;  // none when a task has no timing.json
};

// `aeroasis campaign collect`: when every task of the folder's campaign is done, merges their
// summaries and writes DIR/campaign.json, DIR/campaign.html and DIR/campaign_timing.json
// (atomically); otherwise writes nothing and lists the tasks not done. Errors: a file that
// cannot be read or written.
Result<CollectOutcome> CollectCampaign(const CampaignFolder& folder,
                                       const BootstrapOptions& options);

// "seed 3 static: failed: <reason>" / "seed 4 oracle: not run": one line per task not done.
std::string DescribeNotDone(const TaskStatus& status);

}  // namespace aeroasis::campaign
