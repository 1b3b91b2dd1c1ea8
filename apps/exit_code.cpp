#include "commands.hpp"

namespace aeroasis::apps {
namespace {
int g_exit_code = 0;
}  // namespace

int ExitCode() { return g_exit_code; }
void SetExitCode(int code) { g_exit_code = code; }

void SetExitCode(RunOutcome outcome) {
  switch (outcome) {
    case RunOutcome::kSucceeded:
      return SetExitCode(0);
    case RunOutcome::kFailedPartWay:
      return SetExitCode(1);
    case RunOutcome::kRefusedInput:
      return SetExitCode(2);
  }
}

}  // namespace aeroasis::apps
