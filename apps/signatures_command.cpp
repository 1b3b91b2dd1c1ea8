// `aeroasis signatures learn`: builds science signatures from labelled example images (the format
// of the HiRISE tiles' labels.csv: filename,class_id,class_name,source_observation), one per class
// and named after it, and writes them as an editable YAML signature file. The signatures use the
// learned tile model's outputs beside the hand-made features only where that measures better on
// grouped folds of the examples (CompareFeatureSpaces); otherwise the hand-made features alone.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/analysis/evaluation.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/analysis/tile_model.hpp"
#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/random.hpp"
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
  // "none", or an embedded tile model's name or a model file.
  std::string tile_model = "hirise-tiles";
  // auto: the learned features only where grouped folds of the examples measure them better.
  std::string features = "auto";
  int augment = 2;  // label-preserving copies of each example (rotations/flips, brightness)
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
  std::optional<TileModel> model;
  if (args.tile_model != "none" && args.features != "hand") {
    auto m = LoadTileModel(args.tile_model);
    if (!m) {
      spdlog::error("--tile-model: {}", m.error().message);
      return 2;
    }
    model = std::move(*m);
  }
  const LearnedFeatureLayout layout =
      model ? LearnedFeatureLayout{args.tile_model, model->OutputNames()} : LearnedFeatureLayout{};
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
    // The example, then its augmented copies (seeded by the example's position in the file).
    std::vector<Image> versions{*image};
    for (int a = 0; a < args.augment; ++a) {
      versions.push_back(AugmentExample(*image, Mix64(done * 64 + static_cast<std::size_t>(a))));
    }
    const std::size_t before = examples.size();
    bool ok = true;
    for (std::size_t v = 0; v < versions.size() && ok; ++v) {
      auto features = extractor->ExtractImageFeatures(versions[v]);
      Result<std::vector<double>> embedding = std::vector<double>{};
      if (features && model) embedding = model->Embed(versions[v]);
      if (!features || !embedding) {
        spdlog::warn("skipped {}: {}", path,
                     !features ? features.error().message : embedding.error().message);
        ok = false;
        break;
      }
      features->insert(features->end(), embedding->begin(), embedding->end());
      LabelledExample e{row.label, row.group.empty() ? row.filename : row.group,
                        std::move(*features)};
      e.augmented = v > 0;
      examples.push_back(std::move(e));
    }
    if (!ok) {
      examples.resize(before);  // none of this example's versions, not some
      ++skipped;
      continue;
    }
    ++per_class[row.label];
    if (done % 100 == 0) spdlog::info("features: {} / {} examples", done, rows->size());
  }
  for (const std::string& c : excluded) {
    spdlog::info("class '{}' left out (--exclude-class)", c);
  }
  SignatureLearningOptions options;
  options.l1_penalty = args.l1_penalty;
  options.use_learned_features = model.has_value();
  std::vector<std::string> notes;
  if (model && args.features == "auto") {
    auto c = CompareFeatureSpaces(examples, 1, options, layout);
    if (!c) {
      spdlog::error("{}: {}", args.examples_path, c.error().message);
      return 2;
    }
    options.use_learned_features = c->use_learned;
    notes.push_back(fmt::format(
        "features chosen on {} grouped folds of the examples: balanced accuracy hand-made {:.3f}, "
        "with tile model '{}' {:.3f} -> {}",
        c->folds, c->hand_only, args.tile_model, c->with_learned,
        c->use_learned ? "with the tile model" : "hand-made only"));
    spdlog::info("{}", notes.back());
  }
  // The grey layout: colour images' feature vectors start with the same grey features, so the
  // signatures apply to grey and colour images alike.
  auto set = LearnSignatures(examples, 1, options, layout);
  if (!set) {
    spdlog::error("{}: {}", args.examples_path, set.error().message);
    return 2;
  }
  set->notes = notes;
  set->notes.insert(
      set->notes.begin(),
      fmt::format("learned by `aeroasis signatures learn` from {} ({} examples, {} "
                  "augmented copies each)",
                  args.examples_path, examples.size() / (1 + args.augment), args.augment));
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
  spdlog::info("{} signatures from {} examples ({} skipped) written to {}{}",
               set->signatures.size(), examples.size() / (1 + args.augment), skipped, args.out_path,
               set->tile_model.empty() ? "" : ", using tile model " + set->tile_model);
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
  learn
      ->add_option("--tile-model", args->tile_model,
                   "learned tile model whose outputs signatures may use: an embedded name or a "
                   "model file, or none")
      ->capture_default_str();
  learn
      ->add_option("--features", args->features,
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
  learn->callback([args] { SetExitCode(RunLearn(*args)); });
}

}  // namespace aeroasis::apps
