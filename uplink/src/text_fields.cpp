#include "text_fields.hpp"

#include <fmt/format.h>

#include <cassert>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace aeroasis::uplink_internal {

namespace {

bool IsPrintable(char c) { return c >= 0x20 && c < 0x7f; }

bool IsDigits(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

// Digits with no leading zero (except "0" itself).
bool IsCanonicalInteger(std::string_view s) { return IsDigits(s) && (s == "0" || s[0] != '0'); }

}  // namespace

Error FieldError(const std::string& source, std::string_view field, std::string_view expected,
                 std::string_view got) {
  constexpr std::size_t kShownBytes = 40;
  std::string shown;
  for (std::size_t i = 0; i < got.size() && i < kShownBytes; ++i) {
    const char c = got[i];
    if (IsPrintable(c) && c != '"' && c != '\\') {
      shown += c;
    } else {
      shown += fmt::format("\\x{:02x}", static_cast<unsigned char>(c));
    }
  }
  if (got.size() > kShownBytes) shown += "...";
  return Error{fmt::format("{}: {}: expected {}, got \"{}\"", source, field, expected, shown)};
}

Result<std::string_view> FieldReader::Line(std::string_view what) {
  const std::size_t end = text_.find('\n', pos_);
  if (end == std::string_view::npos) {
    return tl::unexpected(
        FieldError(source_, what, "a line ending in a newline", text_.substr(pos_)));
  }
  const std::string_view line = text_.substr(pos_, end - pos_);
  for (char c : line) {
    if (!IsPrintable(c)) return tl::unexpected(FieldError(source_, what, "printable ASCII", line));
  }
  pos_ = end + 1;
  return line;
}

Result<std::uint64_t> FieldReader::Magic(std::string_view magic) {
  const std::string expected = fmt::format("\"{} <version>\"", magic);
  if (text_.substr(0, magic.size() + 1) != fmt::format("{} ", magic)) {
    return tl::unexpected(FieldError(source_, "format", expected, text_.substr(0, 40)));
  }
  auto line = Line("format");
  if (!line) return tl::unexpected(line.error());
  return ParseCount(line->substr(magic.size() + 1), source_, "format version", 1, 1'000'000);
}

Result<std::string_view> FieldReader::Field(std::string_view name) {
  const std::size_t start = pos_;
  auto line = Line(name);
  if (!line) return line;
  const std::string prefix = fmt::format("{}: ", name);
  if (line->substr(0, prefix.size()) != prefix) {
    pos_ = start;
    return tl::unexpected(
        FieldError(source_, name, fmt::format("a line \"{}<value>\"", prefix), *line));
  }
  return line->substr(prefix.size());
}

Status FieldReader::BlankLine() {
  auto line = Line("header end");
  if (!line) return tl::unexpected(line.error());
  if (!line->empty()) {
    return tl::unexpected(FieldError(source_, "header end", "an empty line", *line));
  }
  return Ok();
}

Result<std::uint64_t> ParseCount(std::string_view value, const std::string& source,
                                 std::string_view field, std::uint64_t min, std::uint64_t max) {
  const std::string expected = fmt::format("an integer in [{}, {}] (digits only)", min, max);
  if (!IsCanonicalInteger(value)) return tl::unexpected(FieldError(source, field, expected, value));
  std::uint64_t n = 0;
  const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), n);
  if (ec != std::errc() || end != value.data() + value.size() || n < min || n > max) {
    return tl::unexpected(FieldError(source, field, expected, value));
  }
  return n;
}

Result<double> ParseSeconds(std::string_view value, const std::string& source,
                            std::string_view field) {
  const std::string expected = fmt::format(
      "mission seconds in [0, {:g}] (digits, optionally a fraction)", kMaxMissionSeconds);
  const std::size_t dot = value.find('.');
  const std::string_view whole = value.substr(0, dot);
  const bool ok_shape = IsCanonicalInteger(whole) &&
                        (dot == std::string_view::npos || IsDigits(value.substr(dot + 1)));
  if (!ok_shape || value.size() > 32) {
    return tl::unexpected(FieldError(source, field, expected, value));
  }
  double s = 0;
  const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), s);
  if (ec != std::errc() || end != value.data() + value.size() || !std::isfinite(s) ||
      s > kMaxMissionSeconds) {
    return tl::unexpected(FieldError(source, field, expected, value));
  }
  return s;
}

bool IsMissionId(std::string_view id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

Result<std::string> ParseMissionId(std::string_view value, const std::string& source,
                                   std::string_view field) {
  if (!IsMissionId(value)) {
    return tl::unexpected(
        FieldError(source, field, "a mission id of 1 to 64 letters, digits, '.', '_', '-'", value));
  }
  return std::string(value);
}

Status ParseHex(std::string_view value, const std::string& source, std::string_view field,
                unsigned char* out, std::size_t size) {
  const auto nibble = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;  // upper case too: one spelling only
  };
  const std::string expected = fmt::format("{} lowercase hex digits", 2 * size);
  if (value.size() != 2 * size) return tl::unexpected(FieldError(source, field, expected, value));
  for (std::size_t i = 0; i < size; ++i) {
    const int hi = nibble(value[2 * i]), lo = nibble(value[2 * i + 1]);
    if (hi < 0 || lo < 0) return tl::unexpected(FieldError(source, field, expected, value));
    out[i] = static_cast<unsigned char>(hi * 16 + lo);
  }
  return Ok();
}

std::string ToHex(const unsigned char* data, std::size_t size) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s(2 * size, '0');
  for (std::size_t i = 0; i < size; ++i) {
    s[2 * i] = kDigits[data[i] >> 4];
    s[2 * i + 1] = kDigits[data[i] & 0xf];
  }
  return s;
}

std::string FormatSeconds(double s) {
  assert(std::isfinite(s) && s >= 0 && s <= kMaxMissionSeconds);
  constexpr int kMaxDecimals = 20;
  std::string text;
  for (int decimals = 0; decimals <= kMaxDecimals; ++decimals) {
    text = fmt::format("{:.{}f}", s, decimals);
    double back = 0;
    std::from_chars(text.data(), text.data() + text.size(), back);
    if (back == s) break;
  }
  return text;
}

}  // namespace aeroasis::uplink_internal

namespace aeroasis::uplink_internal {

Result<std::string> ReadBoundedFile(const std::string& path, std::size_t max_bytes) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) return Fail(fmt::format("{}: no such file", path));
  if (!std::filesystem::is_regular_file(status)) {
    return Fail(fmt::format("{}: expected a regular file, got a folder or a device", path));
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Fail(fmt::format("{}: cannot read its size: {}", path, ec.message()));
  if (size > max_bytes) {
    return Fail(fmt::format("{}: expected at most {} bytes, got {}", path, max_bytes, size));
  }
  std::ifstream in(path, std::ios::binary);
  std::string text(size, '\0');
  if (!in.read(text.data(), static_cast<std::streamsize>(size))) {
    return Fail(fmt::format("{}: cannot read", path));
  }
  return text;
}

}  // namespace aeroasis::uplink_internal
