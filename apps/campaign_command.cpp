// `aeroasis campaign`: Monte Carlo over wind realisations. Each seed is flown by three policies --
// the continuous planner, a static plan flown open-loop, and an oracle plan made with the true
// wind -- so the value of replanning is measured on the same weather.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/mission/mission.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

struct CampaignArgs {
  std::string scenario = "field-demo";
  int runs = 10;
  std::string out_dir;
  int jobs = 0;  // 0: all cores
};

// The q-quantile with linear interpolation between order statistics.
double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

int RunCampaign(const CampaignArgs& args) {
  auto scenario = LoadScenario(args.scenario);
  if (!scenario) {
    spdlog::error("{}", scenario.error().message);
    return 2;
  }
  const std::vector<PlanningPolicy> policies = {PlanningPolicy::kContinuous,
                                                PlanningPolicy::kStatic, PlanningPolicy::kOracle};
  struct Job {
    PlanningPolicy policy;
    std::uint64_t seed;
  };
  std::vector<Job> jobs;
  for (int i = 0; i < args.runs; ++i) {
    for (PlanningPolicy p : policies)
      jobs.push_back({p, scenario->seed + static_cast<std::uint64_t>(i)});
  }
  const int threads = args.jobs > 0
                          ? args.jobs
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  spdlog::info("campaign {}: {} seeds x {} policies on {} threads", scenario->name, args.runs,
               policies.size(), threads);
  std::vector<std::optional<MissionResult>> results(jobs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex error_mutex;
  std::string first_error;
  auto worker = [&] {
    for (std::size_t j = next++; j < jobs.size(); j = next++) {
      Scenario s = *scenario;
      s.seed = jobs[j].seed;
      MissionOptions options;
      options.policy = jobs[j].policy;
      options.progress = false;
      Result<MissionResult> r = Fail("");
      try {
        r = RunMission(s, options);
      } catch (const std::exception& e) {
        // On a worker thread an exception would end the process without a word.
        r = Fail(fmt::format("seed {} {}: unexpected error: {}", jobs[j].seed,
                             PlanningPolicyName(jobs[j].policy), e.what()));
      }
      if (!r) {
        std::lock_guard lock(error_mutex);
        if (first_error.empty()) first_error = r.error().message;
        continue;
      }
      results[j] = std::move(*r);
      spdlog::info("[{}/{}] seed {} {}: science value {:.1f}, {} goals", ++done, jobs.size(),
                   jobs[j].seed, PlanningPolicyName(jobs[j].policy), results[j]->science_value,
                   results[j]->goals_achieved);
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < threads; ++i) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (!first_error.empty()) {
    spdlog::error("{}", first_error);
    return 1;
  }

  nlohmann::json by_policy = nlohmann::json::object();
  for (PlanningPolicy p : policies) {
    std::vector<double> value, goals;
    for (std::size_t j = 0; j < jobs.size(); ++j) {
      if (jobs[j].policy != p) continue;
      value.push_back(results[j]->science_value);
      goals.push_back(results[j]->goals_achieved);
    }
    double mean = 0, goals_mean = 0;
    for (double v : value) mean += v / static_cast<double>(value.size());
    for (double g : goals) goals_mean += g / static_cast<double>(goals.size());
    by_policy[PlanningPolicyName(p)] = {{"mean", mean},
                                        {"p10", Quantile(value, 0.1)},
                                        {"p90", Quantile(value, 0.9)},
                                        {"goals_mean", goals_mean}};
  }
  const double oracle = by_policy["oracle"]["mean"].get<double>();
  for (PlanningPolicy p : policies) {
    const auto& j = by_policy[PlanningPolicyName(p)];
    fmt::print(
        "{:<11} science value mean {:7.2f}  p10 {:7.2f}  p90 {:7.2f}  goals {:5.2f}  "
        "({:.0f}% of oracle)\n",
        PlanningPolicyName(p), j["mean"].get<double>(), j["p10"].get<double>(),
        j["p90"].get<double>(), j["goals_mean"].get<double>(),
        oracle > 0 ? 100 * j["mean"].get<double>() / oracle : 0.0);
  }
  const nlohmann::json out = {
      {"scenario", scenario->name}, {"runs", args.runs}, {"policies", by_policy}};
  const std::filesystem::path dir(
      args.out_dir.empty() ? fmt::format("out/campaign-{}", scenario->name) : args.out_dir);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (auto s = WriteFileAtomically((dir / "campaign.json").string(), JsonText(out, 2) + "\n"); !s) {
    spdlog::error("{}", s.error().message);
    return 1;
  }
  spdlog::info("wrote {}", (dir / "campaign.json").string());
  return 0;
}

}  // namespace

void RegisterCampaignCommand(CLI::App& app) {
  auto args = std::make_shared<CampaignArgs>();
  CLI::App* cmd = app.add_subcommand(
      "campaign", "Monte Carlo over wind realisations: continuous vs static vs oracle planning");
  cmd->add_option("--scenario", args->scenario, "embedded scenario name or a scenario YAML file")
      ->capture_default_str();
  cmd->add_option("--runs", args->runs, "seeds to fly (each by all three policies)")
      ->check(WholeNumberIn(1, 100000))
      ->capture_default_str();
  cmd->add_option("--out", args->out_dir, "output folder (default: out/campaign-<scenario>)");
  cmd->add_option("--jobs", args->jobs, "parallel missions (0, the default: all cores)")
      ->check(WholeNumberIn(0, 1024));
  cmd->callback([args] { SetExitCode(RunCampaign(*args)); });
}

}  // namespace aeroasis::apps
