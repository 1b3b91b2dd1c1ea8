#include "aeroasis/planning/orienteering_instance.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "aeroasis/core/read_file.hpp"

namespace aeroasis {
namespace {

struct Line {
  int number = 0;  // 1-based line number in the file
  std::vector<std::string_view> fields;
};

// Non-empty lines split on blanks (spaces, tabs, CR): the files mix tabs and spaces, and a few end
// with an empty line.
std::vector<Line> SplitLines(std::string_view text) {
  std::vector<Line> lines;
  int number = 0;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    ++number;
    const std::string_view raw = text.substr(begin, end - begin);
    Line line{number, {}};
    std::size_t i = 0;
    while (i < raw.size()) {
      while (i < raw.size() && (raw[i] == ' ' || raw[i] == '\t' || raw[i] == '\r')) ++i;
      std::size_t j = i;
      while (j < raw.size() && raw[j] != ' ' && raw[j] != '\t' && raw[j] != '\r') ++j;
      if (j > i) line.fields.push_back(raw.substr(i, j - i));
      i = j;
    }
    if (!line.fields.empty()) lines.push_back(std::move(line));
    if (end == text.size()) break;
    begin = end + 1;
  }
  return lines;
}

class Parser {
 public:
  explicit Parser(const std::string& source) : source_(source) {}

  tl::unexpected<Error> At(int line, const std::string& what) const {
    return Fail(fmt::format("{}:{}: {}", source_, line, what));
  }

  // A finite number in field `index` (0-based) of `line`, named `field` in errors.
  Result<double> Number(const Line& line, std::size_t index, const char* field) const {
    if (index >= line.fields.size()) {
      return At(line.number, fmt::format("field {} ({}): missing", index + 1, field));
    }
    const std::string_view text = line.fields[index];
    double value = 0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(value)) {
      return At(line.number, fmt::format("field {} ({}): expected a finite number, got '{}'",
                                         index + 1, field, text));
    }
    return value;
  }

  Result<double> NonNegative(const Line& line, std::size_t index, const char* field) const {
    auto v = Number(line, index, field);
    if (v && *v < 0) {
      return At(line.number,
                fmt::format("field {} ({}): expected >= 0, got {}", index + 1, field, *v));
    }
    return v;
  }

  Result<int> Integer(const Line& line, std::size_t index, const char* field, int min) const {
    auto v = Number(line, index, field);
    if (!v) return tl::unexpected(v.error());
    if (*v != std::floor(*v) || *v < min || *v > std::numeric_limits<int>::max()) {
      return At(line.number, fmt::format("field {} ({}): expected an integer >= {}, got {}",
                                         index + 1, field, min, line.fields[index]));
    }
    return static_cast<int>(*v);
  }

  const std::string& source() const { return source_; }

 private:
  const std::string& source_;
};

std::string StemOf(const std::string& source) {
  return std::filesystem::path(source).stem().string();
}

std::vector<double> EuclideanMatrix(const std::vector<double>& x, const std::vector<double>& y,
                                    int decimals) {
  const std::size_t n = x.size();
  std::vector<double> d(n * n, 0.0);
  const double scale = decimals < 0 ? 0 : std::pow(10.0, decimals);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = 0; b < n; ++b) {
      if (a == b) continue;
      const double exact = std::hypot(x[a] - x[b], y[a] - y[b]);
      // The tiny offset keeps a distance that is a whole number of 0.1 in exact arithmetic (and
      // a hair below it in floating point) from being floored one step too far.
      d[a * n + b] = decimals < 0 ? exact : std::floor(exact * scale + 1e-9) / scale;
    }
  }
  return d;
}

Result<OrienteeringInstance> ParseOp(const std::vector<Line>& lines, const Parser& p) {
  const Line& header = lines[0];
  auto tmax = p.NonNegative(header, 0, "Tmax");
  if (!tmax) return tl::unexpected(tmax.error());
  auto paths = p.Integer(header, 1, "P", 1);
  if (!paths) return tl::unexpected(paths.error());
  if (*paths != 1) {
    return p.At(
        header.number,
        fmt::format("field 2 (P): expected 1 path (the planner flies one route), got {}", *paths));
  }
  if (lines.size() > static_cast<std::size_t>(kMaxOrienteeringGoals) + 3) {
    return p.At(lines[kMaxOrienteeringGoals + 3].number,
                fmt::format("{} points after the header: more than start, end and the {} goals the "
                            "planner accepts",
                            lines.size() - 1, kMaxOrienteeringGoals));
  }
  if (lines.size() < 3) {
    return p.At(lines.back().number,
                fmt::format("expected at least 2 points (start and end) after the header, got "
                            "{}",
                            lines.size() - 1));
  }
  OrienteeringInstance inst;
  inst.format = OrienteeringFormat::kOp;
  std::vector<double> x;
  std::vector<double> y;
  RouteProblem& prob = inst.problem;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    const Line& line = lines[k];
    if (line.fields.size() != 3) {
      return p.At(line.number, fmt::format("expected 3 fields 'x y S' for point {}, got {}", k - 1,
                                           line.fields.size()));
    }
    auto px = p.Number(line, 0, "x");
    if (!px) return tl::unexpected(px.error());
    auto py = p.Number(line, 1, "y");
    if (!py) return tl::unexpected(py.error());
    auto score = p.NonNegative(line, 2, "S");
    if (!score) return tl::unexpected(score.error());
    x.push_back(*px);
    y.push_back(*py);
    const int id = static_cast<int>(k - 1);
    inst.point_ids.push_back(id);
    RouteNode node;
    node.id = std::to_string(id);
    node.value = *score;
    prob.nodes.push_back(std::move(node));
  }
  inst.depot_score = prob.nodes[0].value + prob.nodes[1].value;
  prob.nodes[kRouteEndNode].window_close_s = *tmax;
  prob.start_time_s = 0;
  prob.travel_s = EuclideanMatrix(x, y, -1);
  return inst;
}

Result<OrienteeringInstance> ParseOptw(const std::vector<Line>& lines, const Parser& p,
                                       const OrienteeringReadOptions& options) {
  const Line& header = lines[0];
  for (std::size_t f = 0; f < 4; ++f) {
    static const char* const kNames[] = {"k", "v", "N", "t"};
    if (auto v = p.Number(header, f, kNames[f]); !v) return tl::unexpected(v.error());
  }
  auto customers = p.Integer(header, 2, "N", 0);
  if (!customers) return tl::unexpected(customers.error());
  if (*customers > kMaxOrienteeringGoals) {
    return p.At(header.number, fmt::format("field 3 (N): expected at most {} customers (the "
                                           "planner's limit), got {}",
                                           kMaxOrienteeringGoals, *customers));
  }
  if (lines.size() < 2) {
    return p.At(header.number, "expected line 2 'D Q' after the header, the file ends here");
  }
  const Line& second = lines[1];
  if (second.fields.size() != 2) {
    return p.At(second.number,
                fmt::format("expected 2 fields 'D Q', got {}", second.fields.size()));
  }
  for (std::size_t f = 0; f < 2; ++f) {
    static const char* const kNames[] = {"D", "Q"};
    if (auto v = p.Number(second, f, kNames[f]); !v) return tl::unexpected(v.error());
  }
  const std::size_t expected_points = static_cast<std::size_t>(*customers) + 1;
  const std::size_t got_points = lines.size() - 2;
  if (got_points != expected_points) {
    return p.At(
        got_points > expected_points ? lines[2 + expected_points].number : lines.back().number,
        fmt::format("expected N+1 = {} point lines (N = {} on line {}), got {}", expected_points,
                    *customers, header.number, got_points));
  }

  OrienteeringInstance inst;
  inst.format = OrienteeringFormat::kOptw;
  RouteProblem& prob = inst.problem;
  std::vector<double> x;
  std::vector<double> y;
  std::set<int> ids;
  for (std::size_t k = 0; k < expected_points; ++k) {
    const Line& line = lines[2 + k];
    const std::size_t nf = line.fields.size();
    if (nf < 9) {
      return p.At(line.number,
                  fmt::format("expected at least 9 fields 'i x y d S f a ... O C', got {}", nf));
    }
    auto id = p.Integer(line, 0, "i", 0);
    if (!id) return tl::unexpected(id.error());
    if (!ids.insert(*id).second) {
      return p.At(line.number, fmt::format("field 1 (i): vertex {} appears twice", *id));
    }
    auto px = p.Number(line, 1, "x");
    if (!px) return tl::unexpected(px.error());
    auto py = p.Number(line, 2, "y");
    if (!py) return tl::unexpected(py.error());
    auto duration = p.NonNegative(line, 3, "d");
    if (!duration) return tl::unexpected(duration.error());
    auto score = p.NonNegative(line, 4, "S");
    if (!score) return tl::unexpected(score.error());
    for (std::size_t f = 5; f + 2 < nf; ++f) {
      if (auto v = p.Number(line, f, "f/a/list"); !v) return tl::unexpected(v.error());
    }
    auto open = p.Number(line, nf - 2, "O");
    if (!open) return tl::unexpected(open.error());
    auto close = p.Number(line, nf - 1, "C");
    if (!close) return tl::unexpected(close.error());
    if (*close < *open) {
      return p.At(line.number,
                  fmt::format("time window: expected O <= C, got O = {} > C = {}", *open, *close));
    }
    RouteNode node;
    node.id = std::to_string(*id);
    node.value = *score;
    node.service_s = *duration;
    node.window_open_s = *open;
    node.window_close_s = *close;
    if (k == 0) {
      // The depot is both the start (node 0) and the end (node 1).
      inst.depot_score = *score;
      prob.start_time_s = *open;
      prob.nodes.push_back(node);
      prob.nodes.push_back(node);
      inst.point_ids.push_back(*id);
      inst.point_ids.push_back(*id);
      x.insert(x.end(), 2, *px);
      y.insert(y.end(), 2, *py);
    } else {
      prob.nodes.push_back(std::move(node));
      inst.point_ids.push_back(*id);
      x.push_back(*px);
      y.push_back(*py);
    }
  }
  prob.travel_s = EuclideanMatrix(x, y, options.optw_travel_decimals);
  return inst;
}

}  // namespace

Status OrienteeringReadOptions::Validate() const {
  if (optw_travel_decimals < 0 || optw_travel_decimals > 9) {
    return Fail(
        fmt::format("orienteering read options: optw_travel_decimals: expected 0..9, got {}",
                    optw_travel_decimals));
  }
  return Ok();
}

Result<OrienteeringInstance> ParseOrienteeringInstance(std::string_view text,
                                                       const std::string& source,
                                                       const OrienteeringReadOptions& options) {
  if (auto s = options.Validate(); !s) return tl::unexpected(s.error());
  const std::vector<Line> lines = SplitLines(text);
  const Parser parser(source);
  if (lines.empty())
    return Fail(fmt::format("{}:1: empty file, expected an OP or OPTW header", source));
  // The first line tells the formats apart: "Tmax P" (OP) or "k v N t" (OPTW).
  const std::size_t header_fields = lines[0].fields.size();
  Result<OrienteeringInstance> inst;
  if (header_fields == 2) {
    inst = ParseOp(lines, parser);
  } else if (header_fields == 4) {
    inst = ParseOptw(lines, parser, options);
  } else {
    return parser.At(lines[0].number,
                     fmt::format("header: expected 'Tmax P' (OP) or 'k v N t' (OPTW), got {} "
                                 "fields",
                                 header_fields));
  }
  if (!inst) return inst;
  inst->path = source;
  inst->name = StemOf(source);
  if (auto s = inst->problem.Validate(); !s) {
    return Fail(fmt::format("{}: {}", source, s.error().message));
  }
  return inst;
}

Result<OrienteeringInstance> ReadOrienteeringInstance(const std::string& path,
                                                      const OrienteeringReadOptions& options) {
  auto text = ReadWholeFile(path);
  if (!text) return tl::unexpected(text.error());
  return ParseOrienteeringInstance(*text, path, options);
}

}  // namespace aeroasis
