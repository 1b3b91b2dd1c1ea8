// The --overwrite flag of the commands that write a run folder (fly, sim, replay), said once.
#include "commands.hpp"

namespace aeroasis::apps {

void AddOverwriteFlag(CLI::App* cmd, bool* overwrite) {
  cmd->add_flag("--overwrite", *overwrite,
                "replace the outputs of an earlier run in --out, which must otherwise be new or "
                "empty (only a folder an aeroasis run made is ever emptied)");
}

}  // namespace aeroasis::apps
