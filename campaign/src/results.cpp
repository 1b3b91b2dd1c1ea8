#include "aeroasis/campaign/results.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/core/statistics.hpp"
#include "aeroasis/report/html_report.hpp"

namespace aeroasis::campaign {
namespace {

namespace fs = std::filesystem;

double Mean(const std::vector<double>& v) {
  assert(!v.empty());
  double sum = 0;
  for (double x : v) sum += x;  // in seed order, so the same summaries give the same bits
  return sum / static_cast<double>(v.size());
}

nlohmann::json OptionalNumber(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

std::string RatioName(const RatioEstimate& r) { return r.numerator + "/" + r.denominator; }

std::string FormatOptional(const std::optional<double>& v, const char* format = "{:.3f}") {
  return v ? fmt::format(fmt::runtime(format), *v) : std::string("undefined");
}

}  // namespace

const ParameterTable<BootstrapOptions>& BootstrapOptions::Parameters() {
  static const ParameterTable<BootstrapOptions> table({
      {"resamples", &BootstrapOptions::resamples, ParameterRange::Closed(100, 1000000), "",
       "bootstrap resamples of the seeds"},
      {"confidence", &BootstrapOptions::confidence, ParameterRange::Open(0, 1), "",
       "the interval's coverage"},
      {"seed", &BootstrapOptions::seed, ParameterRange::AtLeast(0), "",
       "of the resampling (core Rng)"},
  });
  return table;
}

Status BootstrapOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

RatioEstimate BootstrapRatioOfMeans(const std::vector<double>& numerator,
                                    const std::vector<double>& denominator,
                                    const BootstrapOptions& options) {
  assert(!numerator.empty() && numerator.size() == denominator.size());
  assert(options.Validate());
  RatioEstimate r;
  const double den = Mean(denominator);
  if (den != 0) r.ratio = Mean(numerator) / den;
  Rng rng(options.seed);
  const int n = static_cast<int>(numerator.size());
  std::vector<double> ratios;
  ratios.reserve(static_cast<std::size_t>(options.resamples));
  for (int b = 0; b < options.resamples; ++b) {
    double num_sum = 0, den_sum = 0;
    for (int i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(rng.UniformInt(0, n - 1));
      num_sum += numerator[k];
      den_sum += denominator[k];
    }
    if (den_sum == 0) {
      ++r.undefined_resamples;
      continue;
    }
    ratios.push_back(num_sum / den_sum);
  }
  if (!ratios.empty()) {
    const double tail = (1 - options.confidence) / 2;
    r.ci_low = Quantile(ratios, tail);
    r.ci_high = Quantile(ratios, 1 - tail);
  }
  return r;
}

Result<CampaignResults> MergeSummaries(const CampaignSpec& spec,
                                       const std::vector<TaskSummary>& summaries,
                                       const BootstrapOptions& options) {
  const std::vector<CampaignTask> tasks = Tasks(spec);
  std::map<std::pair<std::uint64_t, std::string>, const TaskSummary*> by_task;
  for (const TaskSummary& s : summaries) {
    if (!by_task.emplace(std::pair{s.seed, s.policy}, &s).second) {
      return Fail(fmt::format("campaign: two summaries of seed {} {}", s.seed, s.policy));
    }
  }
  CampaignResults results;
  results.spec = spec;
  results.bootstrap = options;
  for (std::string_view policy : kPolicies) results.policies.push_back({std::string(policy)});
  for (const CampaignTask& task : tasks) {
    const auto it = by_task.find({task.seed, task.policy});
    if (it == by_task.end()) {
      return Fail(fmt::format("campaign: no summary of seed {} {}", task.seed, task.policy));
    }
    PolicyResult& p = results.policies[task.index % kPolicies.size()];
    p.science_value.push_back(it->second->science_value);
    p.goals_achieved.push_back(it->second->goals_achieved);
    p.reserve_violations += it->second->reserve_violations;
    if (task.index % kPolicies.size() == 0) results.seeds.push_back(task.seed);
    by_task.erase(it);
  }
  if (!by_task.empty()) {
    const auto& [key, s] = *by_task.begin();
    return Fail(
        fmt::format("campaign: a summary of seed {} {}, which is not a task of the campaign",
                    key.first, key.second));
  }
  for (PolicyResult& p : results.policies) {
    p.mean = Mean(p.science_value);
    p.p10 = Quantile(p.science_value, 0.1);
    p.p90 = Quantile(p.science_value, 0.9);
    p.goals_mean = Mean(std::vector<double>(p.goals_achieved.begin(), p.goals_achieved.end()));
  }
  for (std::size_t i = 1; i < results.policies.size(); ++i) {
    RatioEstimate r = BootstrapRatioOfMeans(results.policies[0].science_value,
                                            results.policies[i].science_value, options);
    r.numerator = results.policies[0].policy;
    r.denominator = results.policies[i].policy;
    results.ratios.push_back(std::move(r));
  }
  return results;
}

std::string CampaignJsonText(const CampaignResults& results) {
  nlohmann::json policies = nlohmann::json::object();
  for (const PolicyResult& p : results.policies) {
    policies[p.policy] = {{"mean", p.mean},
                          {"p10", p.p10},
                          {"p90", p.p90},
                          {"goals_mean", p.goals_mean},
                          {"reserve_violations", p.reserve_violations}};
  }
  nlohmann::json ratios = nlohmann::json::object();
  for (const RatioEstimate& r : results.ratios) {
    ratios[RatioName(r)] = {{"ratio", OptionalNumber(r.ratio)},
                            {"ci_low", OptionalNumber(r.ci_low)},
                            {"ci_high", OptionalNumber(r.ci_high)},
                            {"undefined_resamples", r.undefined_resamples}};
  }
  const nlohmann::json out = {{"scenario", results.spec.scenario_name},
                              {"runs", results.spec.runs},
                              {"first_seed", results.spec.first_seed},
                              {"policies", policies},
                              {"ratios", ratios},
                              {"bootstrap",
                               {{"resamples", results.bootstrap.resamples},
                                {"confidence", results.bootstrap.confidence},
                                {"seed", results.bootstrap.seed},
                                {"method", "percentile, paired by seed"}}}};
  return JsonText(out, 2) + "\n";
}

std::string CampaignHtml(const CampaignResults& results) {
  HtmlReport report(
      fmt::format("aeroasis campaign: {}", results.spec.scenario_name),
      fmt::format("{} seeds from {}, each flown by the continuous planner, a static plan and an "
                  "oracle plan",
                  results.spec.runs, results.spec.first_seed));

  Table stats;
  stats.caption = "Science value per policy over the seeds";
  stats.header = {"policy", "mean", "p10", "p90", "goals achieved (mean)", "reserve violations"};
  for (const PolicyResult& p : results.policies) {
    stats.rows.push_back({p.policy, fmt::format("{:.2f}", p.mean), fmt::format("{:.2f}", p.p10),
                          fmt::format("{:.2f}", p.p90), fmt::format("{:.2f}", p.goals_mean),
                          std::to_string(p.reserve_violations)});
  }
  Table ratios;
  ratios.caption = fmt::format(
      "Ratios of mean science value, {:.0f}% percentile bootstrap intervals ({} resamples paired "
      "by seed, seed {})",
      100 * results.bootstrap.confidence, results.bootstrap.resamples, results.bootstrap.seed);
  ratios.header = {"ratio", "value", "interval low", "interval high"};
  for (const RatioEstimate& r : results.ratios) {
    ratios.rows.push_back({RatioName(r), FormatOptional(r.ratio), FormatOptional(r.ci_low),
                           FormatOptional(r.ci_high)});
  }
  report.AddSection("summary", "Summary").AddTable(stats).AddTable(ratios);

  LinePlot cdf;
  cdf.caption = "Distribution of the science value per policy (fraction of seeds at or below)";
  cdf.x_label = "science value";
  cdf.y_label = "fraction of seeds";
  cdf.y_min = 0;
  cdf.y_max = 1;
  LinePlot by_seed;
  by_seed.caption = "Science value of each seed per policy (the same weather for every policy)";
  by_seed.x_label = "seed";
  by_seed.y_label = "science value";
  LinePlot goals;
  goals.caption = "Goals achieved of each seed per policy";
  goals.x_label = "seed";
  goals.y_label = "goals achieved";
  for (const PolicyResult& p : results.policies) {
    PlotSeries c;
    c.name = p.policy;
    c.colour = StateColour(p.policy);
    c.dashed = p.policy == "static";  // often on the oracle's line: both fly one plan
    c.step = true;
    c.markers = true;
    std::vector<double> sorted = p.science_value;
    std::sort(sorted.begin(), sorted.end());
    for (std::size_t i = 0; i < sorted.size(); ++i) {
      c.x.push_back(sorted[i]);
      c.y.push_back(static_cast<double>(i + 1) / static_cast<double>(sorted.size()));
    }
    cdf.series.push_back(c);
    PlotSeries s;
    s.name = p.policy;
    s.colour = c.colour;
    s.markers = true;
    s.dashed = c.dashed;
    PlotSeries g = s;
    for (std::size_t i = 0; i < results.seeds.size(); ++i) {
      s.x.push_back(static_cast<double>(results.seeds[i]));
      s.y.push_back(p.science_value[i]);
      g.x.push_back(static_cast<double>(results.seeds[i]));
      g.y.push_back(p.goals_achieved[i]);
    }
    by_seed.series.push_back(std::move(s));
    goals.series.push_back(std::move(g));
  }
  report.AddSection("distributions", "Distributions").Plot(cdf).Plot(by_seed).Plot(goals);
  return report.Render();
}

std::string PolicyTable(const CampaignResults& results) {
  std::string out;
  const double oracle = results.policies.back().mean;
  for (const PolicyResult& p : results.policies) {
    out += fmt::format(
        "{:<11} science value mean {:7.2f}  p10 {:7.2f}  p90 {:7.2f}  goals {:5.2f}  "
        "({:.0f}% of oracle)\n",
        p.policy, p.mean, p.p10, p.p90, p.goals_mean, oracle > 0 ? 100 * p.mean / oracle : 0.0);
  }
  for (const RatioEstimate& r : results.ratios) {
    out += fmt::format("{:<18} {}  {:.0f}% interval [{}, {}]\n", RatioName(r),
                       FormatOptional(r.ratio), 100 * results.bootstrap.confidence,
                       FormatOptional(r.ci_low), FormatOptional(r.ci_high));
  }
  return out;
}

CampaignTiming SummariseTiming(const std::vector<TaskTiming>& timings) {
  CampaignTiming t;
  t.tasks = static_cast<int>(timings.size());
  double cpu = 0;
  bool all_cpu = !timings.empty();
  for (const TaskTiming& x : timings) {
    t.task_wall_s += x.wall_s;
    t.core_s += x.wall_s * x.cores;
    if (x.cpu_s) {
      cpu += *x.cpu_s;
    } else {
      all_cpu = false;
    }
  }
  if (t.core_s > 0) t.missions_per_core_hour = t.tasks / (t.core_s / 3600);
  if (all_cpu) {
    t.cpu_s = cpu;
    if (cpu > 0) t.missions_per_cpu_hour = t.tasks / (cpu / 3600);
  }
  return t;
}

std::string CampaignTimingJsonText(const CampaignTiming& timing) {
  const nlohmann::json j = {
      {"tasks", timing.tasks},
      {"task_wall_s", timing.task_wall_s},
      {"core_s", timing.core_s},
      {"cpu_s", OptionalNumber(timing.cpu_s)},
      {"missions_per_core_hour", timing.missions_per_core_hour},
      {"missions_per_cpu_hour", OptionalNumber(timing.missions_per_cpu_hour)}};
  return JsonText(j, 2) + "\n";
}

std::string DescribeNotDone(const TaskStatus& status) {
  if (status.state == TaskState::kFailed) {
    return fmt::format("seed {} {}: failed: {}", status.task.seed, status.task.policy,
                       status.reason);
  }
  return fmt::format("seed {} {}: not run", status.task.seed, status.task.policy);
}

Result<CollectOutcome> CollectCampaign(const CampaignFolder& folder,
                                       const BootstrapOptions& options) {
  CollectOutcome outcome;
  std::vector<TaskSummary> summaries;
  std::vector<TaskTiming> timings;
  bool all_timed = true;
  for (TaskStatus& status : ScanTasks(folder.dir(), folder.spec())) {
    if (status.state != TaskState::kDone) {
      outcome.not_done.push_back(std::move(status));
      continue;
    }
    summaries.push_back(*status.summary);
    std::error_code ec;
    const fs::path timing_path = TimingPath(folder.dir(), status.task);
    if (!fs::exists(timing_path, ec)) {
      all_timed = false;
      continue;
    }
    auto timing = ReadTaskTiming(timing_path);
    if (!timing) return tl::unexpected(timing.error());
    timings.push_back(*timing);
  }
  if (!outcome.not_done.empty()) return outcome;
  auto results = MergeSummaries(folder.spec(), summaries, options);
  if (!results) return tl::unexpected(results.error());
  const fs::path& dir = folder.dir();
  if (auto s = WriteFileAtomically((dir / "campaign.json").string(), CampaignJsonText(*results));
      !s) {
    return tl::unexpected(s.error());
  }
  if (auto s = WriteFileAtomically((dir / "campaign.html").string(), CampaignHtml(*results)); !s) {
    return tl::unexpected(s.error());
  }
  if (all_timed) {
    outcome.timing = SummariseTiming(timings);
    if (auto s = WriteFileAtomically((dir / "campaign_timing.json").string(),
                                     CampaignTimingJsonText(*outcome.timing));
        !s) {
      return tl::unexpected(s.error());
    }
  } else {
    // A task run by hand (no timing.json) leaves the campaign unmeasured, never stale figures.
    std::error_code ec;
    fs::remove(dir / "campaign_timing.json", ec);
  }
  outcome.results = std::move(*results);
  return outcome;
}

}  // namespace aeroasis::campaign
