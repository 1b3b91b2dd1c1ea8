#pragma once
#include <CLI/CLI.hpp>

#include "aeroasis/core/run_outcome.hpp"

namespace aeroasis::apps {

// Each Register* adds one subcommand whose callback runs it and sets the exit code.
void RegisterSimCommand(CLI::App& app);
void RegisterInspectCommand(CLI::App& app);
void RegisterPlanCommand(CLI::App& app);
void RegisterReplayCommand(CLI::App& app);
void RegisterDownlinkCommand(CLI::App& app);
void RegisterFlyCommand(CLI::App& app);
void RegisterCampaignCommand(CLI::App& app);
void RegisterSignaturesCommand(CLI::App& app);
void RegisterAnalyzeCommand(CLI::App& app);
void RegisterUplinkCommand(CLI::App& app);

// --overwrite for a command whose --out is a run folder (aeroasis/core/run_folder.hpp).
void AddOverwriteFlag(CLI::App* cmd, bool* overwrite);

int ExitCode();
void SetExitCode(int code);
// The exit code of a run that ended so (README.md, "Exit codes").
void SetExitCode(RunOutcome outcome);

}  // namespace aeroasis::apps
