#pragma once
// Labelled examples and honest evaluation: reading a labels CSV (the format of the HiRISE tiles'
// labels.csv), splitting by group (source observation) so that near-duplicate crops of one
// observation never sit on both sides, and the figures reported (balanced accuracy, AUROC).
#include <cstdint>
#include <string>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

struct LabelRow {
  std::string filename;
  std::string label;
  std::string group;  // empty when the file has no group column
};

// A CSV with a header naming at least `filename` and `class_name` (or `label`); the group comes
// from `source_observation` (or `group`) when present. Errors name the file and line.
Result<std::vector<LabelRow>> ReadLabelsCsv(const std::string& path);

// Fold (0 .. k-1) of every item such that all items of one group share a fold, and each label's
// groups are spread over the folds as evenly as their sizes allow (groups are placed largest
// first, each into the fold holding the fewest items of its main label, ties to the fewest items;
// `seed` breaks ties among equal groups). An empty group counts as a group of its own item.
std::vector<int> GroupedFolds(const std::vector<std::string>& labels,
                              const std::vector<std::string>& groups, int k, std::uint64_t seed);

// Mean over the labels present in `truth` of the recall of each (predictions that are not a label
// of `truth` count as errors). 0 for empty input.
double BalancedAccuracy(const std::vector<std::string>& truth,
                        const std::vector<std::string>& predicted);

// Area under the ROC curve of `scores` for separating positives from the rest (ties count half);
// 0.5 when either side is empty.
double Auroc(const std::vector<double>& scores, const std::vector<bool>& positive);

}  // namespace aeroasis
