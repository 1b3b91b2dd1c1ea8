// `aeroasis signatures learn`: builds science signatures from labelled example images (the format
// of the HiRISE tiles' labels.csv: filename,class_id,class_name,source_observation), one per class
// and named after it, and writes them as an editable YAML signature file.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/analysis/evaluation.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/perception/feature_extraction.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

struct LearnArgs {
  std::string examples_path;
  std::string images_dir;
  std::vector<std::string> exclude_classes;
  std::string out_path = "signatures.yaml";
  double l1_penalty = SignatureLearningOptions{}.l1_penalty;
};

int RunLearn(const LearnArgs& args) {
  auto rows = ReadLabelsCsv(args.examples_path);
  if (!rows) {
    spdlog::error("{}", rows.error().message);
    return 2;
  }
  if (!std::filesystem::is_directory(args.images_dir)) {
    spdlog::error("{}: not a directory", args.images_dir);
    return 2;
  }
  const std::set<std::string> excluded(args.exclude_classes.begin(), args.exclude_classes.end());
  auto extractor = FeatureExtractor::Create();
  if (!extractor) {
    spdlog::error("{}", extractor.error().message);
    return 2;
  }
  std::vector<LabelledExample> examples;
  std::map<std::string, int> per_class;
  int skipped = 0;
  std::size_t done = 0;
  for (const LabelRow& row : *rows) {
    ++done;
    if (excluded.count(row.label)) continue;
    const std::string path = (std::filesystem::path(args.images_dir) / row.filename).string();
    auto image = ReadImageFile(path);
    if (!image) {
      spdlog::warn("skipped: {}", image.error().message);
      ++skipped;
      continue;
    }
    auto features = extractor->ExtractImageFeatures(*image);
    if (!features) {
      spdlog::warn("skipped {}: {}", path, features.error().message);
      ++skipped;
      continue;
    }
    examples.push_back(LabelledExample{row.label, row.group, std::move(*features)});
    ++per_class[row.label];
    if (done % 100 == 0) spdlog::info("features: {} / {} examples", done, rows->size());
  }
  for (const std::string& c : excluded) {
    spdlog::info("class '{}' left out (--exclude-class)", c);
  }
  SignatureLearningOptions options;
  options.l1_penalty = args.l1_penalty;
  // The grey layout: colour images' feature vectors start with the same grey features, so the
  // signatures apply to grey and colour images alike.
  auto set = LearnSignatures(examples, 1, options);
  if (!set) {
    spdlog::error("{}: {}", args.examples_path, set.error().message);
    return 2;
  }
  const std::string text = SignaturesToYaml(*set);
  if (auto s = WriteFileAtomically(args.out_path, text); !s) {
    spdlog::error("{}", s.error().message);
    return 1;
  }
  for (const Signature& s : set->signatures) {
    std::string top;
    for (std::size_t i = 0; i < s.features.size() && i < 3; ++i) {
      top += (i ? ", " : "") + s.features[i].name;
    }
    spdlog::info("signature '{}': {} examples, {} features (strongest: {}){}", s.name,
                 per_class[s.name], s.features.size(), top, s.artefact ? ", artefact" : "");
  }
  spdlog::info("{} signatures from {} examples ({} skipped) written to {}", set->signatures.size(),
               examples.size(), skipped, args.out_path);
  return 0;
}

}  // namespace

void RegisterSignaturesCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("signatures", "Science signatures: learn them from examples");
  cmd->require_subcommand(1);
  auto args = std::make_shared<LearnArgs>();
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
  learn->add_option("--out", args->out_path, "signature YAML file to write")->capture_default_str();
  learn->callback([args] { SetExitCode(RunLearn(*args)); });
}

}  // namespace aeroasis::apps
