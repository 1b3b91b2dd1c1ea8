#pragma once
#include <string>
#include <string_view>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

// An instant read from an ISO-8601 timestamp. Recorded flights carry either UTC ('Z' suffix) or a
// camera's local clock with no zone; both give consistent differences within one flight.
struct Timestamp {
  double seconds = 0.0;  // since 1970-01-01T00:00:00 of the timestamp's own clock
  bool is_utc = false;
};

// Accepts YYYY-MM-DDTHH:MM:SS[.fff][Z] (also with a space instead of 'T').
Result<Timestamp> ParseIso8601(std::string_view text);

// Formats seconds since the Unix epoch (UTC) as YYYY-MM-DDTHH:MM:SS.mmmZ.
std::string FormatIso8601Utc(double unix_s);

}  // namespace aeroasis
