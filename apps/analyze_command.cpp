// `aeroasis analyze`: signatures matched, novelty and bad data scored and downlink priority given
// to each image of a folder, one CSV row per image (analysis/image_folder_tools.hpp).
#include <CLI/CLI.hpp>
#include <memory>

#include "aeroasis/analysis/image_folder_tools.hpp"
#include "commands.hpp"

namespace aeroasis::apps {

void RegisterAnalyzeCommand(CLI::App& app) {
  auto args = std::make_shared<FolderAnalysisRun>();
  CLI::App* cmd = app.add_subcommand(
      "analyze", "Match signatures, score novelty and bad data, and prioritize a folder of images");
  cmd->add_option("--signatures", args->signatures_path,
                  "signature YAML file, or the name of an embedded set (e.g. hirise-tiles)")
      ->required();
  cmd->add_option("--images", args->images_dir, "folder of images")->required();
  cmd->add_option("--labels", args->labels_path,
                  "optional labels CSV (filename,class_name,...) to report accuracy against");
  cmd->add_option("--out", args->out_path, "results CSV to write")->capture_default_str();
  cmd->callback([args] { SetExitCode(AnalyzeImageFolder(*args)); });
}

}  // namespace aeroasis::apps
