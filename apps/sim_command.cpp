#include "commands.hpp"

namespace aeroasis::apps {
namespace {
int g_exit_code = 0;
}
int ExitCode() { return g_exit_code; }
void SetExitCode(int code) { g_exit_code = code; }
void RegisterSimCommand(CLI::App& app) { app.add_subcommand("sim", "Fly a scripted route"); }
}  // namespace aeroasis::apps
