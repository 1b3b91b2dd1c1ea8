#include "aeroasis/core/time_format.hpp"

#include <fmt/format.h>

#include <charconv>
#include <chrono>
#include <cmath>

namespace aeroasis {
namespace {

bool ParseFixedInt(std::string_view s, std::size_t pos, std::size_t len, int* out) {
  if (pos + len > s.size()) return false;
  const char* first = s.data() + pos;
  const char* last = first + len;
  auto [ptr, ec] = std::from_chars(first, last, *out);
  return ec == std::errc() && ptr == last;
}

}  // namespace

Result<Timestamp> ParseIso8601(std::string_view text) {
  const auto bad = [&](std::string_view why) {
    return Fail(fmt::format("expected an ISO-8601 time YYYY-MM-DDTHH:MM:SS[.fff][Z], got '{}' ({})",
                            text, why));
  };
  int year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0;
  if (text.size() < 19 || !ParseFixedInt(text, 0, 4, &year) || text[4] != '-' ||
      !ParseFixedInt(text, 5, 2, &month) || text[7] != '-' || !ParseFixedInt(text, 8, 2, &day) ||
      (text[10] != 'T' && text[10] != ' ') || !ParseFixedInt(text, 11, 2, &hour) ||
      text[13] != ':' || !ParseFixedInt(text, 14, 2, &minute) || text[16] != ':' ||
      !ParseFixedInt(text, 17, 2, &second)) {
    return bad("malformed");
  }
  double fraction = 0.0;
  std::size_t pos = 19;
  if (pos < text.size() && text[pos] == '.') {
    std::size_t end = pos + 1;
    while (end < text.size() && text[end] >= '0' && text[end] <= '9') ++end;
    if (end == pos + 1) return bad("empty fraction");
    double scale = 0.1;
    for (std::size_t i = pos + 1; i < end; ++i, scale *= 0.1) fraction += (text[i] - '0') * scale;
    pos = end;
  }
  bool utc = false;
  if (pos < text.size() && text[pos] == 'Z') {
    utc = true;
    ++pos;
  }
  if (pos != text.size()) return bad("trailing characters");
  const std::chrono::year_month_day ymd{std::chrono::year(year), std::chrono::month(month),
                                        std::chrono::day(day)};
  if (!ymd.ok() || hour > 23 || minute > 59 || second > 60) return bad("out of range");
  const auto days = std::chrono::sys_days(ymd).time_since_epoch().count();
  return Timestamp{
      static_cast<double>(days) * 86400.0 + hour * 3600.0 + minute * 60.0 + second + fraction, utc};
}

std::string FormatIso8601Utc(double unix_s) {
  const double whole = std::floor(unix_s);
  int millis = static_cast<int>(std::lround((unix_s - whole) * 1000.0));
  auto secs = static_cast<long long>(whole);
  if (millis == 1000) {
    millis = 0;
    ++secs;
  }
  long long days = secs / 86400;
  long long rem = secs % 86400;
  if (rem < 0) {
    rem += 86400;
    --days;
  }
  const std::chrono::year_month_day ymd{std::chrono::sys_days(std::chrono::days(days))};
  return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}.{:03d}Z", int(ymd.year()),
                     unsigned(ymd.month()), unsigned(ymd.day()), rem / 3600, (rem / 60) % 60,
                     rem % 60, millis);
}

}  // namespace aeroasis
