// `aeroasis analyze`: runs science analysis over a folder of images with a signature file and
// writes one row per image:
//   filename,best_signature,match_score,novelty_score,bad_data,priority
// best_signature/match_score: the best-matching signature and its score in [0, 1]; novelty_score:
// how new the image is against the images analysed before it (DEMUD-style, in file-name order);
// bad_data: an artefact (no-data fill, saturation, blur, or an artefact signature); priority: the
// full image's downlink value after the redundancy discount against the images before it.
// With --labels, it also reports the balanced accuracy against the labels that have a signature
// and how well novelty ranks the images whose label has none.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/analysis/evaluation.hpp"
#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/prioritization.hpp"
#include "aeroasis/analysis/signature_library.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/csv.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

struct AnalyzeArgs {
  std::string signatures_path;
  std::string images_dir;
  std::string labels_path;
  std::string out_path = "results.csv";
};

bool IsImageFile(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".tif" || ext == ".tiff" ||
         ext == ".bmp" || ext == ".pgm" || ext == ".ppm";
}

int RunAnalyze(const AnalyzeArgs& args) {
  auto set = LoadSignatureSet(args.signatures_path);
  if (!set) {
    spdlog::error("{}", set.error().message);
    return 2;
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(args.images_dir, ec)) {
    spdlog::error("{}: not a directory", args.images_dir);
    return 2;
  }
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(args.images_dir, ec)) {
    if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    spdlog::error("{}: no images (.jpg, .png, .tif, ...) in the folder", args.images_dir);
    return 2;
  }
  std::map<std::string, std::string> labels;
  if (!args.labels_path.empty()) {
    auto rows = ReadLabelsCsv(args.labels_path);
    if (!rows) {
      spdlog::error("{}", rows.error().message);
      return 2;
    }
    for (const LabelRow& r : *rows) labels[r.filename] = r.label;
  }
  auto analyzer = ImageAnalyzer::Create(*set);
  if (!analyzer) {
    spdlog::error("{}", analyzer.error().message);
    return 2;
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
    record.bytes = static_cast<std::uint64_t>(std::filesystem::file_size(files[i], ec));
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
    return 1;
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
  return analysed > 0 ? 0 : 1;
}

}  // namespace

void RegisterAnalyzeCommand(CLI::App& app) {
  auto args = std::make_shared<AnalyzeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "analyze", "Match signatures, score novelty and bad data, and prioritize a folder of images");
  cmd->add_option("--signatures", args->signatures_path,
                  "signature YAML file, or the name of an embedded set (e.g. hirise-tiles)")
      ->required();
  cmd->add_option("--images", args->images_dir, "folder of images")->required();
  cmd->add_option("--labels", args->labels_path,
                  "optional labels CSV (filename,class_name,...) to report accuracy against");
  cmd->add_option("--out", args->out_path, "results CSV to write")->capture_default_str();
  cmd->callback([args] { SetExitCode(RunAnalyze(*args)); });
}

}  // namespace aeroasis::apps
