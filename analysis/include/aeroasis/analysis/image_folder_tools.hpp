#pragma once
// The ground's science tools over folders of images (`aeroasis signatures learn`, `aeroasis
// analyze`): each reads its inputs, logs what it did and skipped, and writes one file.
#include <string>
#include <vector>

#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/core/run_outcome.hpp"

namespace aeroasis {

// Which features learned signatures may use.
enum class LearnedFeatureChoice {
  kAuto,      // the tile model's outputs only where grouped folds of the examples measure better
  kHandMade,  // the hand-made features alone
  kBoth,      // the hand-made features and the tile model's outputs, always
};

struct SignatureLearningRun {
  // Labelled examples in the HiRISE tiles' labels.csv format:
  // filename,class_id,class_name,source_observation.
  std::string examples_path;
  std::string images_dir;                    // the example images
  std::vector<std::string> exclude_classes;  // left out (e.g. to test novelty on one)
  std::string out_path = "signatures.yaml";  // the editable YAML signature file written
  double l1_penalty = SignatureLearningOptions{}.l1_penalty;
  std::string tile_model = "hirise-tiles";  // an embedded tile model's name or file; "none"
  LearnedFeatureChoice features = LearnedFeatureChoice::kAuto;
  int augment = 2;  // label-preserving copies of each example (rotations/flips, brightness)
};

// One signature per class, named after it. Refused: the labels or the tile model do not load, the
// images folder is not one, the examples cannot be learned from; failed part-way: the file could
// not be written. An image that does not read or give features is skipped, named in the log.
RunOutcome LearnSignaturesFromExamples(const SignatureLearningRun& run);

struct FolderAnalysisRun {
  std::string signatures_path;  // a signature YAML file or an embedded set's name
  std::string images_dir;
  std::string labels_path;  // optional labels CSV to report accuracy against
  std::string out_path = "results.csv";
};

// One CSV row per image, in file-name order:
//   filename,best_signature,match_score,novelty_score,bad_data,priority
// best_signature/match_score: the best-matching signature and its score in [0, 1]; novelty_score:
// how new the image is against the images analysed before it (DEMUD-style); bad_data: an
// artefact (no-data fill, saturation, blur, or an artefact signature); priority: the full image's
// downlink value after the redundancy discount against the images before it. With labels, the
// log gives the balanced accuracy against the labels that have a signature and how well novelty
// ranks the images whose label has none. Refused: the signatures, the folder or the labels do not
// load, no images; failed part-way: no image analysed, the CSV not written.
RunOutcome AnalyzeImageFolder(const FolderAnalysisRun& run);

}  // namespace aeroasis
