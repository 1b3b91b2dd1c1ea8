#include "aeroasis/analysis/image_folder_tools.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/analysis/evaluation.hpp"
#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/prioritization.hpp"
#include "aeroasis/analysis/signature_library.hpp"
#include "aeroasis/analysis/tile_model.hpp"
#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/csv.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/perception/feature_extraction.hpp"
#include "aeroasis/vehicle/image_io.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".tif" || ext == ".tiff" ||
         ext == ".bmp" || ext == ".pgm" || ext == ".ppm";
}

}  // namespace

RunOutcome LearnSignaturesFromExamples(const SignatureLearningRun& args) {
  auto rows = ReadLabelsCsv(args.examples_path);
  if (!rows) {
    spdlog::error("{}", rows.error().message);
    return RunOutcome::kRefusedInput;
  }
  if (!fs::is_directory(args.images_dir)) {
    spdlog::error("{}: not a directory", args.images_dir);
    return RunOutcome::kRefusedInput;
  }
  const std::set<std::string> excluded(args.exclude_classes.begin(), args.exclude_classes.end());
  std::optional<TileModel> model;
  if (args.tile_model != "none" && args.features != LearnedFeatureChoice::kHandMade) {
    auto m = LoadTileModel(args.tile_model);
    if (!m) {
      spdlog::error("--tile-model: {}", m.error().message);
      return RunOutcome::kRefusedInput;
    }
    model = std::move(*m);
  }
  const LearnedFeatureLayout layout =
      model ? LearnedFeatureLayout{args.tile_model, model->OutputNames()} : LearnedFeatureLayout{};
  auto extractor = FeatureExtractor::Create();
  if (!extractor) {
    spdlog::error("{}", extractor.error().message);
    return RunOutcome::kRefusedInput;
  }
  std::vector<LabelledExample> examples;
  std::map<std::string, int> per_class;
  int skipped = 0;
  std::size_t done = 0;
  for (const LabelRow& row : *rows) {
    ++done;
    if (excluded.count(row.label)) continue;
    const std::string path = (fs::path(args.images_dir) / row.filename).string();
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
  if (model && args.features == LearnedFeatureChoice::kAuto) {
    auto c = CompareFeatureSpaces(examples, 1, options, layout);
    if (!c) {
      spdlog::error("{}: {}", args.examples_path, c.error().message);
      return RunOutcome::kRefusedInput;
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
    return RunOutcome::kRefusedInput;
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
    return RunOutcome::kFailedPartWay;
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
  return RunOutcome::kSucceeded;
}

RunOutcome AnalyzeImageFolder(const FolderAnalysisRun& args) {
  auto set = LoadSignatureSet(args.signatures_path);
  if (!set) {
    spdlog::error("{}", set.error().message);
    return RunOutcome::kRefusedInput;
  }
  std::error_code ec;
  if (!fs::is_directory(args.images_dir, ec)) {
    spdlog::error("{}: not a directory", args.images_dir);
    return RunOutcome::kRefusedInput;
  }
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(args.images_dir, ec)) {
    if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    spdlog::error("{}: no images (.jpg, .png, .tif, ...) in the folder", args.images_dir);
    return RunOutcome::kRefusedInput;
  }
  std::map<std::string, std::string> labels;
  if (!args.labels_path.empty()) {
    auto rows = ReadLabelsCsv(args.labels_path);
    if (!rows) {
      spdlog::error("{}", rows.error().message);
      return RunOutcome::kRefusedInput;
    }
    for (const LabelRow& r : *rows) labels[r.filename] = r.label;
  }
  auto analyzer = ImageAnalyzer::Create(*set);
  if (!analyzer) {
    spdlog::error("{}", analyzer.error().message);
    return RunOutcome::kRefusedInput;
  }
  spdlog::info("{}: {} signatures; {} images in {}", args.signatures_path, set->signatures.size(),
               files.size(), args.images_dir);
  // Loose images carry no location, so redundancy is by signature alone; the body is moot.
  Prioritizer prioritizer(analyzer->signatures(), Ellipsoid::Wgs84());

  std::string csv = "filename,best_signature,match_score,novelty_score,bad_data,priority\n";
  std::vector<std::string> truth, predicted;
  std::vector<double> novelty;
  std::vector<bool> unknown_label;
  int skipped = 0, analysed = 0, bad = 0;
  for (std::size_t i = 0; i < files.size(); ++i) {
    const std::string name = files[i].filename().string();
    auto image = ReadImageFile(files[i].string());
    if (!image) {
      spdlog::warn("skipped: {}", image.error().message);
      ++skipped;
      continue;
    }
    auto a = analyzer->AnalyzeImage(*image);
    if (!a) {
      spdlog::warn("skipped {}: {}", files[i].string(), a.error().message);
      ++skipped;
      continue;
    }
    ImageRecord record;
    record.id = name;
    record.bytes = static_cast<std::uint64_t>(fs::file_size(files[i], ec));
    record.width_px = image->width;
    record.height_px = image->height;
    const std::vector<PlannedProduct> products = prioritizer.Queue(record, *a, nullptr);
    const std::string best =
        a->matches.best >= 0 ? set->signatures[static_cast<std::size_t>(a->matches.best)].name : "";
    csv += fmt::format("{},{},{:.4f},{:.4f},{},{:.4f}\n", CsvCell(name), CsvCell(best),
                       a->matches.best_score, a->novelty, a->bad_data ? "true" : "false",
                       products.front().product.value);
    ++analysed;
    bad += a->bad_data;
    if (const auto it = labels.find(name); it != labels.end()) {
      const bool known = set->Find(it->second).has_value();
      if (known) {
        truth.push_back(it->second);
        predicted.push_back(best);
      }
      novelty.push_back(a->novelty);
      unknown_label.push_back(!known);
    }
    if ((i + 1) % 100 == 0) spdlog::info("analysed {} / {} images", i + 1, files.size());
  }
  if (auto s = WriteFileAtomically(args.out_path, csv); !s) {
    spdlog::error("{}", s.error().message);
    return RunOutcome::kFailedPartWay;
  }
  spdlog::info("{} images analysed ({} bad data), {} skipped; results written to {}", analysed, bad,
               skipped, args.out_path);
  if (!args.labels_path.empty()) {
    spdlog::info("against {}: balanced accuracy {:.3f} over {} labelled images with a signature",
                 args.labels_path, BalancedAccuracy(truth, predicted), truth.size());
    const auto unknown = std::count(unknown_label.begin(), unknown_label.end(), true);
    if (unknown > 0 && unknown < static_cast<long>(unknown_label.size())) {
      spdlog::info("novelty AUROC {:.3f} for the {} images whose label has no signature",
                   Auroc(novelty, unknown_label), unknown);
    }
  }
  return analysed > 0 ? RunOutcome::kSucceeded : RunOutcome::kFailedPartWay;
}

}  // namespace aeroasis
