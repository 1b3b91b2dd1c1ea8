#include "cli_checks.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include "aeroasis/core/utf8.hpp"

namespace aeroasis::apps {
namespace {

// The text as given, escaped so that the error message stays UTF-8.
std::string Quoted(const std::string& text) { return "'" + EscapeInvalidUtf8(text) + "'"; }

template <class T>
bool ParseWhole(const std::string& text, T* value) {
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (first != last && *first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, *value);
  return first != last && ec == std::errc() && ptr == last;
}

}  // namespace

CLI::Validator NumberIn(double min, double max, const std::string& unit) {
  const std::string expected =
      fmt::format("a number in [{:g}, {:g}]{}", min, max, unit.empty() ? "" : " " + unit);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        double v = 0;
        const char* first = text.data();
        const char* last = text.data() + text.size();
        if (first != last && *first == '+') ++first;
        const auto [ptr, ec] = std::from_chars(first, last, v);
        if (first == last || ec != std::errc() || ptr != last || !std::isfinite(v) || v < min ||
            v > max) {
          return fmt::format("expected {}, got {}", expected, Quoted(text));
        }
        return "";
      },
      fmt::format("NUMBER in [{:g}, {:g}]{}", min, max, unit.empty() ? "" : " " + unit));
}

CLI::Validator WholeNumberIn(std::int64_t min, std::int64_t max) {
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        std::int64_t v = 0;
        if (!ParseWhole(text, &v) || v < min || v > max) {
          return fmt::format("expected a whole number in [{}, {}], got {}", min, max, Quoted(text));
        }
        return "";
      },
      fmt::format("INT in [{}, {}]", min, max));
}

CLI::Validator SeedNumber() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        std::uint64_t v = 0;
        if (!ParseWhole(text, &v)) {
          return fmt::format("expected a seed, a whole number in [0, {}], got {}",
                             std::numeric_limits<std::uint64_t>::max(), Quoted(text));
        }
        return "";
      },
      "SEED in [0, 2^64-1]");
}

CLI::Validator OneOf(std::vector<std::string> words) {
  const std::string listed = fmt::format("{}", fmt::join(words, ", "));
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        if (std::find(words.begin(), words.end(), text) != words.end()) return "";
        return fmt::format("expected one of {}, got {}", listed, Quoted(text));
      },
      fmt::format("one of {}", listed));
}

}  // namespace aeroasis::apps
