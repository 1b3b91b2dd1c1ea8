// The aeroasis command line. Each subcommand lives in its own file and registers itself here.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"aeroasis: onboard autonomous science for a planetary aerobot"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "aeroasis 0.1.0");
  aeroasis::apps::RegisterSimCommand(app);
  aeroasis::apps::RegisterInspectCommand(app);
  aeroasis::apps::RegisterPlanCommand(app);
  aeroasis::apps::RegisterReplayCommand(app);
  aeroasis::apps::RegisterDownlinkCommand(app);
  aeroasis::apps::RegisterFlyCommand(app);
  aeroasis::apps::RegisterCampaignCommand(app);
  aeroasis::apps::RegisterSignaturesCommand(app);
  aeroasis::apps::RegisterAnalyzeCommand(app);
  aeroasis::apps::RegisterUplinkCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return aeroasis::apps::ExitCode();
}
