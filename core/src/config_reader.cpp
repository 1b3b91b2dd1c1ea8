#include "aeroasis/core/config_reader.hpp"

#include <fmt/format.h>
#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <map>
#include <set>

#include "aeroasis/core/read_file.hpp"
#include "aeroasis/core/utf8.hpp"

namespace aeroasis {

struct ConfigDocument::State {
  std::string source;
  YAML::Node root;
  std::optional<std::string> first_error;
  std::set<std::string> read_paths;

  void Record(std::string message) {
    if (!first_error) first_error = std::move(message);
  }
};

namespace {

std::string JoinPath(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : fmt::format("{}.{}", parent, key);
}

const char* KindName(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Null:
      return "an empty value";
    case YAML::NodeType::Scalar:
      return "a scalar";
    default:
      return "nothing";
  }
}

std::optional<double> ParseDouble(const std::string& s) {
  double v = 0;
  const char* first = s.data();
  const char* last = s.data() + s.size();
  if (first != last && *first == '+') ++first;
  auto [ptr, ec] = std::from_chars(first, last, v);
  if (ec != std::errc() || ptr != last || !std::isfinite(v)) return std::nullopt;
  return v;
}

// What yaml-cpp accepts but a configuration must not hold, as an error naming the field: text
// that is not UTF-8 (YAML is UTF-8, and every name read here ends up in JSON and HTML outputs), a
// key that is a list or a mapping rather than a field name, and a key written twice in one
// mapping (yaml-cpp would keep the first silently).
// Aliases make the document a graph: a cycle (`a: &x [*x]`) or aliases of aliases (a "billion
// laughs" document) would make this walk endless or exponential, so it gives up past yaml-cpp's
// own nesting limit or past this many values visited.
constexpr int kMaxYamlDepth = 500;
constexpr std::size_t kMaxYamlValues = 1'000'000;

std::optional<std::string> StructureProblem(const YAML::Node& node, const std::string& path,
                                            const std::string& source, int depth,
                                            std::size_t* values_left) {
  if (depth > kMaxYamlDepth || *values_left == 0) {
    return fmt::format(
        "{}: line {}: {}: nested too deeply or too many values (more than {} levels or {} values, "
        "aliases expanded)",
        source, node.Mark().line + 1,
        path.empty() ? "top level"
                     : EscapeInvalidUtf8(path.size() > 60 ? path.substr(0, 60) + "..." : path),
        kMaxYamlDepth, kMaxYamlValues);
  }
  --*values_left;
  const auto not_utf8 = [&](const std::string& field, const std::string& text,
                            const YAML::Mark& mark) -> std::optional<std::string> {
    const auto bad = FirstInvalidUtf8(text);
    if (!bad) return std::nullopt;
    return fmt::format(
        "{}: line {}: {}: expected UTF-8 text, got byte 0x{:02X} at offset {} in '{}'", source,
        mark.line + 1, EscapeInvalidUtf8(field), static_cast<unsigned char>(text[*bad]), *bad,
        EscapeInvalidUtf8(text));
  };
  if (node.IsScalar()) return not_utf8(path, node.Scalar(), node.Mark());
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      if (auto p = StructureProblem(node[i], fmt::format("{}[{}]", path, i), source, depth + 1,
                                    values_left)) {
        return p;
      }
    }
    return std::nullopt;
  }
  if (!node.IsMap()) return std::nullopt;
  std::map<std::string, int> first_line;  // key -> its line (1-based)
  for (const auto& kv : node) {
    const int line = kv.first.Mark().line + 1;
    if (!kv.first.IsScalar()) {
      return fmt::format("{}: line {}: {}: expected a field name as the key, got {}", source, line,
                         path.empty() ? "top level" : EscapeInvalidUtf8(path), KindName(kv.first));
    }
    const std::string& key = kv.first.Scalar();
    const std::string child = JoinPath(path, key);
    if (auto p = not_utf8(child, key, kv.first.Mark())) return p;
    if (const auto [it, inserted] = first_line.emplace(key, line); !inserted) {
      return fmt::format("{}: line {}: {}: repeated (first at line {}); a field may appear once",
                         source, line, child, it->second);
    }
    if (auto p = StructureProblem(kv.second, child, source, depth + 1, values_left)) return p;
  }
  return std::nullopt;
}

void FindUnknown(const YAML::Node& node, const std::string& path, const std::set<std::string>& read,
                 std::optional<std::string>* unknown) {
  if (*unknown) return;
  if (node.IsMap()) {
    for (const auto& kv : node) {
      const std::string child = JoinPath(path, kv.first.Scalar());
      if (!read.count(child)) {
        *unknown = child;
        return;
      }
      FindUnknown(kv.second, child, read, unknown);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      const std::string child = fmt::format("{}[{}]", path, i);
      if (read.count(child)) FindUnknown(node[i], child, read, unknown);
    }
  }
}

}  // namespace

Result<ConfigDocument> ConfigDocument::Parse(std::string_view text, std::string source_name) {
  auto state = std::make_shared<State>();
  state->source = std::move(source_name);
  try {
    state->root = YAML::Load(std::string(text));
  } catch (const YAML::DeepRecursion& e) {
    // yaml-cpp words this one "bad file"; the limit is its own (about 500 levels).
    return Fail(fmt::format(
        "{}: line {}, column {}: lists and mappings nested too deeply for the YAML reader",
        state->source, e.mark.line + 1, e.mark.column + 1));
  } catch (const YAML::Exception& e) {
    return Fail(fmt::format("{}: line {}, column {}: not valid YAML ({})", state->source,
                            e.mark.line + 1, e.mark.column + 1, e.msg));
  }
  if (!state->root.IsMap()) {
    return Fail(fmt::format("{}: expected a YAML mapping at the top level, got {}", state->source,
                            KindName(state->root)));
  }
  std::size_t values_left = kMaxYamlValues;
  if (auto problem = StructureProblem(state->root, "", state->source, 0, &values_left)) {
    return Fail(*problem);
  }
  return ConfigDocument(std::move(state));
}

Result<ConfigDocument> ConfigDocument::LoadFile(const std::string& path) {
  auto text = ReadWholeFile(path);
  if (!text) return tl::unexpected(text.error());
  return Parse(*text, path);
}

ConfigNode ConfigDocument::Root() const {
  return ConfigNode(state_, std::make_shared<YAML::Node>(state_->root), "");
}

const std::string& ConfigDocument::source() const { return state_->source; }

Status ConfigDocument::Finish() const {
  if (state_->first_error) return Fail(*state_->first_error);
  std::optional<std::string> unknown;
  FindUnknown(state_->root, "", state_->read_paths, &unknown);
  if (unknown) {
    return Fail(fmt::format("{}: {}: unknown field (misspelt, or not part of this format)",
                            state_->source, *unknown));
  }
  return Ok();
}

ConfigNode::ConfigNode(std::shared_ptr<ConfigDocument::State> state,
                       std::shared_ptr<YAML::Node> node, std::string path)
    : state_(std::move(state)), node_(std::move(node)), path_(std::move(path)) {}

std::string ConfigNode::FieldPath(std::string_view key) const { return JoinPath(path_, key); }

bool ConfigNode::Has(std::string_view key) const {
  return node_->IsMap() && (*node_)[std::string(key)].IsDefined() &&
         !(*node_)[std::string(key)].IsNull();
}

void ConfigNode::Reject(std::string_view key, std::string_view expected,
                        std::string_view got) const {
  state_->Record(
      fmt::format("{}: {}: expected {}, got {}", state_->source, FieldPath(key), expected, got));
}

std::optional<std::string> ConfigNode::Scalar(std::string_view key, bool required,
                                              std::string_view expected) const {
  const std::string field = FieldPath(key);
  state_->read_paths.insert(field);
  const YAML::Node value = (*node_)[std::string(key)];
  if (!value.IsDefined() || value.IsNull()) {
    if (required) Reject(key, expected, "nothing (the field is required)");
    return std::nullopt;
  }
  if (!value.IsScalar()) {
    Reject(key, expected, KindName(value));
    return std::nullopt;
  }
  return value.Scalar();
}

double ConfigNode::Number(std::string_view key, double min, double max) const {
  const std::string expected = fmt::format("a number in [{}, {}]", min, max);
  const auto text = Scalar(key, true, expected);
  if (!text) return min;
  const auto v = ParseDouble(*text);
  if (!v || *v < min || *v > max) {
    Reject(key, expected, fmt::format("'{}'", *text));
    return min;
  }
  return *v;
}

double ConfigNode::Number(std::string_view key, double min, double max,
                          double default_value) const {
  if (!Has(key)) {
    state_->read_paths.insert(FieldPath(key));
    return default_value;
  }
  return Number(key, min, max);
}

std::optional<double> ConfigNode::OptionalNumber(std::string_view key, double min,
                                                 double max) const {
  if (!Has(key)) {
    state_->read_paths.insert(FieldPath(key));
    return std::nullopt;
  }
  return Number(key, min, max);
}

std::int64_t ConfigNode::Integer(std::string_view key, std::int64_t min, std::int64_t max) const {
  const std::string expected = fmt::format("an integer in [{}, {}]", min, max);
  const auto text = Scalar(key, true, expected);
  if (!text) return min;
  std::int64_t v = 0;
  auto [ptr, ec] = std::from_chars(text->data(), text->data() + text->size(), v);
  if (ec != std::errc() || ptr != text->data() + text->size() || v < min || v > max) {
    Reject(key, expected, fmt::format("'{}'", *text));
    return min;
  }
  return v;
}

std::int64_t ConfigNode::Integer(std::string_view key, std::int64_t min, std::int64_t max,
                                 std::int64_t default_value) const {
  if (!Has(key)) {
    state_->read_paths.insert(FieldPath(key));
    return default_value;
  }
  return Integer(key, min, max);
}

std::uint64_t ConfigNode::Seed(std::string_view key, std::uint64_t default_value) const {
  if (!Has(key)) {
    state_->read_paths.insert(FieldPath(key));
    return default_value;
  }
  const auto text = Scalar(key, true, "a non-negative integer seed");
  if (!text) return default_value;
  std::uint64_t v = 0;
  auto [ptr, ec] = std::from_chars(text->data(), text->data() + text->size(), v);
  if (ec != std::errc() || ptr != text->data() + text->size()) {
    Reject(key, "a non-negative integer seed", fmt::format("'{}'", *text));
    return default_value;
  }
  return v;
}

std::string ConfigNode::String(std::string_view key) const {
  const auto text = Scalar(key, true, "a string");
  if (text && text->empty()) Reject(key, "a non-empty string", "''");
  return text.value_or("");
}

std::string ConfigNode::String(std::string_view key, std::string default_value) const {
  const auto text = Scalar(key, false, "a string");
  return text.value_or(std::move(default_value));
}

std::string ConfigNode::Choice(std::string_view key,
                               std::initializer_list<std::string_view> allowed) const {
  std::string expected = "one of";
  for (auto a : allowed) expected += fmt::format(" '{}'", a);
  const auto text = Scalar(key, true, expected);
  if (!text) return std::string(*allowed.begin());
  for (auto a : allowed) {
    if (*text == a) return *text;
  }
  Reject(key, expected, fmt::format("'{}'", *text));
  return std::string(*allowed.begin());
}

std::string ConfigNode::Choice(std::string_view key,
                               std::initializer_list<std::string_view> allowed,
                               std::string default_value) const {
  if (!Has(key)) {
    state_->read_paths.insert(FieldPath(key));
    return default_value;
  }
  return Choice(key, allowed);
}

bool ConfigNode::Bool(std::string_view key, bool default_value) const {
  const auto text = Scalar(key, false, "true or false");
  if (!text) return default_value;
  if (*text == "true" || *text == "yes") return true;
  if (*text == "false" || *text == "no") return false;
  Reject(key, "true or false", fmt::format("'{}'", *text));
  return default_value;
}

ConfigNode ConfigNode::Child(std::string_view key) const {
  const std::string field = FieldPath(key);
  state_->read_paths.insert(field);
  const YAML::Node value = (*node_)[std::string(key)];
  if (!value.IsDefined() || !value.IsMap()) {
    Reject(key, "a mapping",
           value.IsDefined() ? KindName(value) : "nothing (the field is required)");
    return ConfigNode(state_, std::make_shared<YAML::Node>(YAML::NodeType::Map), field);
  }
  return ConfigNode(state_, std::make_shared<YAML::Node>(value), field);
}

std::optional<ConfigNode> ConfigNode::OptionalChild(std::string_view key) const {
  if (!Has(key)) {
    state_->read_paths.insert(FieldPath(key));
    return std::nullopt;
  }
  return Child(key);
}

std::optional<std::string> ConfigNode::SubtreeYaml(std::string_view key) const {
  state_->read_paths.insert(FieldPath(key));
  const YAML::Node value = (*node_)[std::string(key)];
  if (!value.IsDefined() || value.IsNull()) return std::nullopt;
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << std::string(key) << YAML::Value << value << YAML::EndMap;
  return std::string(out.c_str());
}

std::vector<ConfigNode> ConfigNode::List(std::string_view key, bool required) const {
  const std::string field = FieldPath(key);
  state_->read_paths.insert(field);
  const YAML::Node value = (*node_)[std::string(key)];
  std::vector<ConfigNode> items;
  if (!value.IsDefined() || value.IsNull()) {
    if (required) Reject(key, "a list of mappings", "nothing (the field is required)");
    return items;
  }
  if (!value.IsSequence()) {
    Reject(key, "a list of mappings", KindName(value));
    return items;
  }
  for (std::size_t i = 0; i < value.size(); ++i) {
    const std::string item_path = fmt::format("{}[{}]", field, i);
    state_->read_paths.insert(item_path);
    if (!value[i].IsMap()) {
      state_->Record(fmt::format("{}: {}: expected a mapping, got {}", state_->source, item_path,
                                 KindName(value[i])));
      continue;
    }
    items.emplace_back(state_, std::make_shared<YAML::Node>(value[i]), item_path);
  }
  return items;
}

GeoPoint ReadGeoPoint(const ConfigNode& node, double default_alt_m) {
  GeoPoint p;
  p.lat_deg = node.Number("lat_deg", -90, 90);
  p.lon_deg = node.Number("lon_deg", -180, 180);
  p.alt_m = node.Number("alt_m", -1000, 20000, default_alt_m);
  return p;
}

}  // namespace aeroasis
