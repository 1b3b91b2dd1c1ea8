#include "aeroasis/core/parameters.hpp"

#include <fmt/format.h>

#include <cmath>

namespace aeroasis {

bool ParameterRange::Contains(double value) const {
  if (std::isnan(value)) return false;
  if (std::isinf(value)) return infinity_allowed && (value > 0 ? std::isinf(max) : std::isinf(min));
  if (min_open ? !(value > min) : !(value >= min)) return false;
  if (max_open ? !(value < max) : !(value <= max)) return false;
  return true;
}

std::string ParameterRange::Text() const {
  if (infinity_allowed) {
    ParameterRange finite = *this;
    finite.infinity_allowed = false;
    return finite.Text() + " or infinity";
  }
  const bool has_min = std::isfinite(min), has_max = std::isfinite(max);
  if (has_min && has_max) {
    return fmt::format("{}{}, {}{}", min_open ? '(' : '[', min, max, max_open ? ')' : ']');
  }
  if (has_min) return fmt::format("{} {}", min_open ? ">" : ">=", min);
  if (has_max) return fmt::format("{} {}", max_open ? "<" : "<=", max);
  return "finite";
}

std::string FormatParameterValue(const ParameterValue& value) {
  return std::visit(
      [](const auto& v) -> std::string {
        using V = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<V, std::monostate>) {
          return "none";
        } else if constexpr (std::is_same_v<V, std::string>) {
          return "'" + v + "'";
        } else {
          return fmt::format("{}", v);
        }
      },
      value);
}

Status CheckParameter(std::string_view source, std::string_view name, const ParameterRange& range,
                      std::string_view unit, const ParameterValue& value) {
  double number = 0;
  if (const auto* d = std::get_if<double>(&value)) {
    number = *d;
  } else if (const auto* i = std::get_if<std::int64_t>(&value)) {
    number = static_cast<double>(*i);
  } else if (const auto* u = std::get_if<std::uint64_t>(&value)) {
    number = static_cast<double>(*u);
  } else {
    return Ok();  // a flag, a text or an unset optional: nothing to range-check
  }
  if (range.Contains(number)) return Ok();
  return Fail(fmt::format("{}.{}: expected {}{}{}, got {}", source, name, range.Text(),
                          unit.empty() ? "" : " ", unit, FormatParameterValue(value)));
}

std::string ParameterTableMarkdown(const std::vector<ParameterInfo>& parameters) {
  std::string out = "| name | default | range | unit | description |\n|---|---|---|---|---|\n";
  for (const ParameterInfo& p : parameters) {
    const std::string default_value =
        p.unset_meaning.empty() ? p.default_value
                                : fmt::format("{} ({})", p.default_value, p.unset_meaning);
    out += fmt::format("| `{}` | {} | {} | {} | {} |\n", p.name, default_value, p.range, p.unit,
                       p.description);
  }
  return out;
}

void AppendParameters(std::vector<ParameterInfo>& all, std::vector<ParameterInfo> more) {
  for (ParameterInfo& p : more) all.push_back(std::move(p));
}

}  // namespace aeroasis
