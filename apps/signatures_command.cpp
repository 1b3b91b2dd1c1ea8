// `aeroasis signatures learn`: one science signature per class of labelled example images,
// written as an editable YAML signature file (analysis/image_folder_tools.hpp).
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "aeroasis/analysis/image_folder_tools.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"

namespace aeroasis::apps {

void RegisterSignaturesCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("signatures", "Science signatures: learn them from examples");
  cmd->require_subcommand(1);
  auto args = std::make_shared<SignatureLearningRun>();
  auto features = std::make_shared<std::string>("auto");
  CLI::App* learn = cmd->add_subcommand(
      "learn", "Learn one signature per class from labelled example images and write them as YAML");
  learn
      ->add_option("--examples", args->examples_path,
                   "labels CSV with columns filename, class_name (and source_observation)")
      ->required();
  learn->add_option("--images", args->images_dir, "folder holding the example images")->required();
  learn->add_option("--exclude-class", args->exclude_classes,
                    "leave this class out (repeatable), e.g. to test novelty on it");
  learn
      ->add_option("--l1", args->l1_penalty,
                   "L1 penalty: larger keeps fewer features per signature")
      ->check(NumberIn(0, 10))
      ->capture_default_str();
  learn
      ->add_option("--tile-model", args->tile_model,
                   "learned tile model whose outputs signatures may use: an embedded name or a "
                   "model file, or none")
      ->capture_default_str();
  learn
      ->add_option("--features", *features,
                   "auto: the tile model's outputs only where grouped folds of the examples "
                   "measure them better; hand: hand-made only; both: always both")
      ->check(CLI::IsMember({"auto", "hand", "both"}))
      ->capture_default_str();
  learn
      ->add_option("--augment", args->augment,
                   "label-preserving copies (rotation/flip, brightness, contrast) per example")
      ->check(CLI::Range(0, 7))
      ->capture_default_str();
  learn->add_option("--out", args->out_path, "signature YAML file to write")->capture_default_str();
  learn->callback([args, features] {
    args->features = *features == "hand"   ? LearnedFeatureChoice::kHandMade
                     : *features == "both" ? LearnedFeatureChoice::kBoth
                                           : LearnedFeatureChoice::kAuto;
    SetExitCode(LearnSignaturesFromExamples(*args));
  });
}

}  // namespace aeroasis::apps
