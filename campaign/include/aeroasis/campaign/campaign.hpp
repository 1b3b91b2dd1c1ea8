#pragma once
// A campaign end to end: Monte Carlo over wind realisations. Each seed is flown by three policies
// -- the continuous planner, a static plan flown open-loop, and an oracle plan made with the true
// wind -- so the value of replanning is measured on the same weather. Each (seed, policy) is a
// task with a folder of its own (layout.hpp); an engine runs the tasks not done yet (engines.hpp),
// and the collect step merges their summaries (results.hpp).
#include <filesystem>
#include <string>

#include "aeroasis/campaign/layout.hpp"
#include "aeroasis/campaign/slurm.hpp"
#include "aeroasis/core/run_outcome.hpp"

namespace aeroasis::campaign {

enum class CampaignEngine {
  kLocal,  // this machine's cores
  kSlurm,  // a Slurm job array
};
const char* CampaignEngineName(CampaignEngine engine);  // "local", "slurm"

struct CampaignRunOptions {
  std::string scenario = "field-demo";  // an embedded scenario's name or a scenario YAML file
  int runs = 10;                        // seeds, from the scenario's own, each flown by kPolicies
  std::string out_dir;                  // the campaign folder; empty: out/campaign-<scenario name>
  CampaignEngine engine = CampaignEngine::kLocal;
  int jobs = 0;  // local: parallel missions; 0: all cores
  SlurmOptions slurm;
  bool wait = true;  // slurm: follow the job to its end, then collect
};

// Runs the tasks of the campaign not done yet into its folder, then collects. Refused: options
// out of range, a scenario that does not load, a folder of another campaign or of other things;
// failed part-way: a task not done (named), the engine could not run.
RunOutcome RunCampaign(const CampaignRunOptions& options);

// The collect step: merges the folder's task summaries into campaign.json and campaign.html and
// prints the policy table. Failed part-way while a task is not done (each is named).
RunOutcome CollectCampaignFolder(const CampaignFolder& folder);
// The same for a folder made earlier. Refused: not a campaign folder.
RunOutcome CollectCampaignFolder(const std::filesystem::path& dir);

}  // namespace aeroasis::campaign
