#include "aeroasis/analysis/evaluation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <numeric>
#include <sstream>

#include "aeroasis/core/csv.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/core/read_file.hpp"
#include "aeroasis/core/utf8.hpp"

namespace aeroasis {

namespace {

int Column(const std::vector<std::string>& header, std::initializer_list<const char*> names) {
  for (const char* n : names) {
    const auto it = std::find(header.begin(), header.end(), n);
    if (it != header.end()) return static_cast<int>(it - header.begin());
  }
  return -1;
}

}  // namespace

Result<std::vector<LabelRow>> ReadLabelsCsv(const std::string& path) {
  auto text = ReadWholeFile(path);
  if (!text) return tl::unexpected(text.error());
  std::istringstream in(*text);
  std::string line;
  if (!std::getline(in, line)) return Fail(path + ": empty file (expected a header line)");
  auto header_cells = SplitCsvLine(line);
  if (!header_cells) return Fail(fmt::format("{}: line 1: {}", path, header_cells.error().message));
  const std::vector<std::string> header = std::move(*header_cells);
  const int file_col = Column(header, {"filename"});
  const int label_col = Column(header, {"class_name", "label"});
  const int group_col = Column(header, {"source_observation", "group"});
  if (file_col < 0 || label_col < 0) {
    return Fail(
        fmt::format("{}: line 1: expected a header with columns filename and class_name "
                    "(or label), got '{}'",
                    path, line));
  }
  std::vector<LabelRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    auto split = SplitCsvLine(line);
    if (!split) return Fail(fmt::format("{}: line {}: {}", path, line_no, split.error().message));
    const std::vector<std::string> cells = std::move(*split);
    const int need = std::max({file_col, label_col, group_col}) + 1;
    if (static_cast<int>(cells.size()) < need) {
      return Fail(fmt::format("{}: line {}: expected at least {} columns, got {}", path, line_no,
                              need, cells.size()));
    }
    LabelRow r{cells[static_cast<std::size_t>(file_col)],
               cells[static_cast<std::size_t>(label_col)],
               group_col >= 0 ? cells[static_cast<std::size_t>(group_col)] : ""};
    if (r.filename.empty() || r.label.empty()) {
      return Fail(fmt::format("{}: line {}: {}: expected a non-empty value", path, line_no,
                              r.filename.empty() ? "filename" : header[label_col]));
    }
    // A class name becomes a signature's name in YAML, JSON and HTML outputs: it must be text.
    if (const auto bad = FirstInvalidUtf8(r.label)) {
      return Fail(
          fmt::format("{}: line {}: {}: expected UTF-8 text, got byte 0x{:02X} at offset {}", path,
                      line_no, header[label_col], static_cast<unsigned char>(r.label[*bad]), *bad));
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

std::vector<int> GroupedFolds(const std::vector<std::string>& labels,
                              const std::vector<std::string>& groups, int k, std::uint64_t seed) {
  const std::size_t n = labels.size();
  std::map<std::string, std::vector<std::size_t>> members;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string key =
        i < groups.size() && !groups[i].empty() ? "g:" + groups[i] : fmt::format("item:{}", i);
    members[key].push_back(i);
  }
  struct Group {
    std::vector<std::size_t> items;
    std::string main_label;
    std::uint64_t tie = 0;
  };
  std::vector<Group> list;
  for (auto& [key, items] : members) {
    std::map<std::string, int> count;
    for (const std::size_t i : items) ++count[labels[i]];
    const auto main =
        std::max_element(count.begin(), count.end(),
                         [](const auto& a, const auto& b) { return a.second < b.second; });
    list.push_back(Group{items, main->first, Mix64(seed ^ std::hash<std::string>{}(key))});
  }
  std::sort(list.begin(), list.end(), [](const Group& a, const Group& b) {
    if (a.items.size() != b.items.size()) return a.items.size() > b.items.size();
    return a.tie < b.tie;
  });
  std::vector<int> fold(n, 0);
  std::map<std::string, std::vector<int>> label_count;
  std::vector<int> total(static_cast<std::size_t>(k), 0);
  for (const Group& g : list) {
    std::vector<int>& lc = label_count[g.main_label];
    lc.resize(static_cast<std::size_t>(k), 0);
    int best = 0;
    for (int f = 1; f < k; ++f) {
      const auto fs = static_cast<std::size_t>(f), bs = static_cast<std::size_t>(best);
      if (lc[fs] < lc[bs] || (lc[fs] == lc[bs] && total[fs] < total[bs])) best = f;
    }
    for (const std::size_t i : g.items) {
      fold[i] = best;
      std::vector<int>& counts = label_count[labels[i]];
      counts.resize(static_cast<std::size_t>(k), 0);
      ++counts[static_cast<std::size_t>(best)];
    }
    total[static_cast<std::size_t>(best)] += static_cast<int>(g.items.size());
  }
  return fold;
}

double BalancedAccuracy(const std::vector<std::string>& truth,
                        const std::vector<std::string>& predicted) {
  std::map<std::string, std::pair<int, int>> per;  // label -> (correct, total)
  for (std::size_t i = 0; i < truth.size() && i < predicted.size(); ++i) {
    auto& [correct, total] = per[truth[i]];
    ++total;
    if (predicted[i] == truth[i]) ++correct;
  }
  if (per.empty()) return 0.0;
  double sum = 0;
  for (const auto& [label, ct] : per) sum += double(ct.first) / ct.second;
  return sum / static_cast<double>(per.size());
}

double Auroc(const std::vector<double>& scores, const std::vector<bool>& positive) {
  std::vector<std::size_t> order(scores.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return scores[a] < scores[b]; });
  double pos = 0, neg = 0, rank_sum = 0;
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j < order.size() && scores[order[j]] == scores[order[i]]) ++j;
    const double mid_rank = 0.5 * (double(i) + double(j - 1)) + 1.0;
    for (std::size_t t = i; t < j; ++t) {
      if (positive[order[t]]) {
        rank_sum += mid_rank;
        ++pos;
      } else {
        ++neg;
      }
    }
    i = j;
  }
  if (pos == 0 || neg == 0) return 0.5;
  return (rank_sum - pos * (pos + 1) / 2) / (pos * neg);
}

}  // namespace aeroasis
