#pragma once
// The strict line format shared by the uplink's files (messages, key files, the window state):
// a first line "<magic> <version>", then "name: value" lines in a fixed order. Every value is
// printable ASCII; every number has one spelling (no sign, no leading zero), so a file has exactly
// one accepted encoding and no two byte strings mean the same message.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "aeroasis/core/result.hpp"

namespace aeroasis::uplink_internal {

class FieldReader {
 public:
  FieldReader(std::string_view text, std::string source)
      : text_(text), source_(std::move(source)) {}

  // The first line: `magic` and a decimal version. The version read is returned (the caller
  // decides which it supports); a different magic is an error.
  Result<std::uint64_t> Magic(std::string_view magic);
  // The next line, which must be "name: value".
  Result<std::string_view> Field(std::string_view name);
  // The next line must be empty (the end of a header).
  Status BlankLine();
  std::size_t pos() const { return pos_; }
  void Skip(std::size_t bytes) { pos_ += bytes; }
  std::string_view rest() const { return text_.substr(pos_); }
  const std::string& source() const { return source_; }

 private:
  Result<std::string_view> Line(std::string_view what);

  std::string_view text_;
  std::string source_;
  std::size_t pos_ = 0;
};

// "<source>: <field>: expected <expected>, got <got>" (the project's wording); `got` is quoted
// and shortened, and non-printable bytes are shown as \xNN.
Error FieldError(const std::string& source, std::string_view field, std::string_view expected,
                 std::string_view got);

// A decimal integer in [min, max], one spelling only.
Result<std::uint64_t> ParseCount(std::string_view value, const std::string& source,
                                 std::string_view field, std::uint64_t min, std::uint64_t max);
// Non-negative mission seconds: digits, optionally a fraction; at most kMaxMissionSeconds.
Result<double> ParseSeconds(std::string_view value, const std::string& source,
                            std::string_view field);
// A mission id: 1..64 of [A-Za-z0-9._-].
Result<std::string> ParseMissionId(std::string_view value, const std::string& source,
                                   std::string_view field);
bool IsMissionId(std::string_view id);
// Exactly 2 * out.size() lowercase hex digits.
Status ParseHex(std::string_view value, const std::string& source, std::string_view field,
                unsigned char* out, std::size_t size);
std::string ToHex(const unsigned char* data, std::size_t size);
// Mission seconds as ParseSeconds reads them: plain digits, the fewest decimals that read back
// as the same value.
std::string FormatSeconds(double s);

// Mission times above this (about 31 years) are not a mission's.
constexpr double kMaxMissionSeconds = 1e9;

}  // namespace aeroasis::uplink_internal

namespace aeroasis::uplink_internal {

// A regular file of at most max_bytes, read whole; errors name the path.
Result<std::string> ReadBoundedFile(const std::string& path, std::size_t max_bytes);

}  // namespace aeroasis::uplink_internal
