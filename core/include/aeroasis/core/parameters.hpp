#pragma once
// Tunables declared once, as PX4 declares a module's parameters: each field of an options struct
// has one declaration (name, member, range with open or closed ends, unit, one-line description)
// and its default stays in the struct's initialiser. Validate, Describe and the listing a README
// or `--help` shows all read that one declaration, so a range, a unit or a default cannot drift
// between the header, the .cpp and the documentation.
//
//   const ParameterTable<ExecutiveOptions>& ExecutiveOptions::Parameters() {
//     static const ParameterTable<ExecutiveOptions> table({
//         {"tick_rate_hz", &ExecutiveOptions::tick_rate_hz, ParameterRange::OpenClosed(0, 1000),
//          "Hz", "how often the control loop runs"},
//     });
//     return table;
//   }
#include <cassert>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

// The values a range is checked against: [min, max] with either end open, closed or absent
// (unbounded). A range demands a finite number unless it allows infinity (WithInfinity) at an
// unbounded end.
struct ParameterRange {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false;
  bool max_open = false;
  bool infinity_allowed = false;

  static ParameterRange Closed(double lo, double hi) { return {lo, hi, false, false, false}; }
  static ParameterRange Open(double lo, double hi) { return {lo, hi, true, true, false}; }
  static ParameterRange OpenClosed(double lo, double hi) { return {lo, hi, true, false, false}; }
  static ParameterRange ClosedOpen(double lo, double hi) { return {lo, hi, false, true, false}; }
  static ParameterRange AtLeast(double lo) { return {lo, kInfinity, false, false, false}; }
  static ParameterRange Above(double lo) { return {lo, kInfinity, true, false, false}; }
  static ParameterRange Finite() { return {}; }
  // Also infinity at an unbounded end ("for good").
  ParameterRange WithInfinity() const {
    ParameterRange r = *this;
    r.infinity_allowed = true;
    return r;
  }

  bool Contains(double value) const;
  // "[0, 1]", "(0, 1000]", ">= 0", "> 0", "finite", ">= 0 or infinity".
  std::string Text() const;

  static constexpr double kInfinity = std::numeric_limits<double>::infinity();
};

// A field's value, whatever its type; std::monostate is an optional field left unset.
using ParameterValue =
    std::variant<std::monostate, bool, std::int64_t, std::uint64_t, double, std::string>;

// "0.25", "true", "none", "'text'".
std::string FormatParameterValue(const ParameterValue& value);

// What a listing shows of one declaration.
struct ParameterInfo {
  std::string name;  // with the owner's prefix: "executive.tick_rate_hz"
  std::string default_value;
  std::string range;  // empty for a flag or a text
  std::string unit;   // empty: unitless
  std::string description;
  std::string unset_meaning;  // an optional field's: what is done while it is unset
};

// A Markdown table of declarations (name, default, range, unit, description): for a module's
// README and `--help`.
std::string ParameterTableMarkdown(const std::vector<ParameterInfo>& parameters);

// Checks one value against its declaration: "{source}.{name}: expected {range}[ unit], got {v}".
Status CheckParameter(std::string_view source, std::string_view name, const ParameterRange& range,
                      std::string_view unit, const ParameterValue& value);

// One field's declaration. Flags and texts have no range. An optional number is unset by default
// (its std::optional is empty) and checked against its range and unit only when set;
// `unset_meaning` says what is done while it is unset ("the flight's own"), for a listing and
// `--help`.
template <class Field>
struct IsOptional : std::false_type {};
template <class Value>
struct IsOptional<std::optional<Value>> : std::true_type {};

template <class Owner>
struct Parameter {
  using Member =
      std::variant<double Owner::*, int Owner::*, std::int64_t Owner::*, std::uint64_t Owner::*,
                   bool Owner::*, std::string Owner::*, std::optional<double> Owner::*,
                   std::optional<int> Owner::*, std::optional<std::uint64_t> Owner::*>;
  template <class Field>
  Parameter(std::string_view name_in, Field Owner::*member_in, ParameterRange range_in,
            std::string_view unit_in, std::string_view description_in,
            std::string_view unset_meaning_in = {})
      : name(name_in),
        member(member_in),
        range(range_in),
        unit(unit_in),
        description(description_in),
        unset_meaning(unset_meaning_in),
        read_(&ReadAs<Field>) {
    assert(unset_meaning.empty() || IsOptional<Field>::value);  // only an optional can be unset
  }

  std::string_view name;
  Member member;
  ParameterRange range;
  std::string_view unit;
  std::string_view description;
  std::string_view unset_meaning;  // empty for a field that always has a value

  ParameterValue Read(const Owner& owner) const { return read_(owner, member); }

 private:
  // One reader per field type, chosen where the declaration is made: no path of the program
  // reads a field as another type.
  template <class Field>
  static ParameterValue ReadAs(const Owner& owner, const Member& member) {
    const Field& field = owner.*std::get<Field Owner::*>(member);
    if constexpr (std::is_same_v<Field, std::optional<int>>) {
      if (!field) return std::monostate{};
      return static_cast<std::int64_t>(*field);
    } else if constexpr (std::is_same_v<Field, std::optional<double>> ||
                         std::is_same_v<Field, std::optional<std::uint64_t>>) {
      if (!field) return std::monostate{};
      return *field;
    } else if constexpr (std::is_same_v<Field, int>) {
      return static_cast<std::int64_t>(field);
    } else {
      return field;
    }
  }
  ParameterValue (*read_)(const Owner&, const Member&);
};

// Every declaration of one options struct, in the order a listing shows them.
template <class Owner>
class ParameterTable {
 public:
  explicit ParameterTable(std::vector<Parameter<Owner>> parameters)
      : parameters_(std::move(parameters)) {}

  // The first field out of its range, named "{source}.{field}".
  Status Validate(const Owner& owner, std::string_view source) const {
    for (const Parameter<Owner>& p : parameters_) {
      if (Status s = CheckParameter(source, p.name, p.range, p.unit, p.Read(owner)); !s) return s;
    }
    return Ok();
  }
  // "name=value name=value ...": the effective values, for a run's log.
  std::string Describe(const Owner& owner) const {
    std::string out;
    for (const Parameter<Owner>& p : parameters_) {
      if (!out.empty()) out += ' ';
      out += std::string(p.name) + "=" + FormatParameterValue(p.Read(owner));
    }
    return out;
  }
  // The declarations with the struct's defaults, each name prefixed "{prefix}.".
  std::vector<ParameterInfo> List(std::string_view prefix) const {
    const Owner defaults{};
    std::vector<ParameterInfo> out;
    for (const Parameter<Owner>& p : parameters_) {
      const ParameterValue v = p.Read(defaults);
      const bool ranged =
          !std::holds_alternative<bool>(v) && !std::holds_alternative<std::string>(v);
      out.push_back(
          {prefix.empty() ? std::string(p.name) : std::string(prefix) + "." + std::string(p.name),
           FormatParameterValue(v), ranged ? p.range.Text() : std::string(), std::string(p.unit),
           std::string(p.description), std::string(p.unset_meaning)});
    }
    return out;
  }
  const std::vector<Parameter<Owner>>& parameters() const { return parameters_; }

 private:
  std::vector<Parameter<Owner>> parameters_;
};

// Appends `more` to `all`: a struct holding others lists theirs after its own.
void AppendParameters(std::vector<ParameterInfo>& all, std::vector<ParameterInfo> more);

}  // namespace aeroasis
