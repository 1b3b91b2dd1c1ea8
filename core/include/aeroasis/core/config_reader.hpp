#pragma once
// Validated reading of YAML configuration (scenarios, goal files, signatures). Every read names its
// field; the first problem found becomes the error of Finish(), worded as
//   "<source>: <field.path>: expected <what>, got <what was there>".
// Keys that no reader asked for are reported as unknown fields, so a typo never goes unnoticed.
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"

namespace YAML {
class Node;
}

namespace aeroasis {

class ConfigNode;

class ConfigDocument {
 public:
  static Result<ConfigDocument> LoadFile(const std::string& path);
  static Result<ConfigDocument> Parse(std::string_view text, std::string source_name);

  ConfigNode Root() const;
  // The first error recorded by any read, else an unknown-field error, else success.
  Status Finish() const;
  const std::string& source() const;

  struct State;

 private:
  explicit ConfigDocument(std::shared_ptr<State> state) : state_(std::move(state)) {}
  std::shared_ptr<State> state_;
};

// A mapping in the document. Reads return the value, or on error record it and return the fallback
// (the caller must then fail the whole load through ConfigDocument::Finish()).
class ConfigNode {
 public:
  ConfigNode(std::shared_ptr<ConfigDocument::State> state, std::shared_ptr<YAML::Node> node,
             std::string path);

  const std::string& path() const { return path_; }
  bool Has(std::string_view key) const;

  double Number(std::string_view key, double min, double max) const;
  double Number(std::string_view key, double min, double max, double default_value) const;
  std::optional<double> OptionalNumber(std::string_view key, double min, double max) const;
  std::int64_t Integer(std::string_view key, std::int64_t min, std::int64_t max) const;
  std::int64_t Integer(std::string_view key, std::int64_t min, std::int64_t max,
                       std::int64_t default_value) const;
  std::uint64_t Seed(std::string_view key, std::uint64_t default_value) const;
  std::string String(std::string_view key) const;
  std::string String(std::string_view key, std::string default_value) const;
  std::string Choice(std::string_view key, std::initializer_list<std::string_view> allowed) const;
  std::string Choice(std::string_view key, std::initializer_list<std::string_view> allowed,
                     std::string default_value) const;
  bool Bool(std::string_view key, bool default_value) const;

  ConfigNode Child(std::string_view key) const;
  std::optional<ConfigNode> OptionalChild(std::string_view key) const;
  // A sequence of mappings; an absent key gives an empty list when optional.
  std::vector<ConfigNode> List(std::string_view key, bool required) const;

  // The key and its value as YAML text ("key:" then the value), for a reader in a module above
  // core that parses it as a document of its own (a scenario's goals are read by planning);
  // nullopt when absent. Field paths in that reader's errors then start at `key`.
  std::optional<std::string> SubtreeYaml(std::string_view key) const;

  // Records a problem with a field that the typed reads cannot express (a cross-field rule).
  void Reject(std::string_view key, std::string_view expected, std::string_view got) const;

 private:
  std::optional<std::string> Scalar(std::string_view key, bool required,
                                    std::string_view expected) const;
  std::string FieldPath(std::string_view key) const;

  std::shared_ptr<ConfigDocument::State> state_;
  std::shared_ptr<YAML::Node> node_;
  std::string path_;
};

// A place in a configuration file: lat_deg, lon_deg and alt_m (ellipsoidal; default_alt_m when
// absent), each range-checked.
GeoPoint ReadGeoPoint(const ConfigNode& node, double default_alt_m);

}  // namespace aeroasis
