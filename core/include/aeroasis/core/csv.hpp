#pragma once
// The CSV the project reads (recorded flights' poses.csv, label files): one record a line,
// RFC 4180 quoting without embedded newlines.
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

// `text` without leading and trailing whitespace.
std::string_view TrimWhitespace(std::string_view text);

// The cells of one record. Unquoted cells are trimmed; quoted ones are kept as written ("" is a
// quote inside a quoted cell). Error: an unterminated quoted cell (the caller names file and line).
Result<std::vector<std::string>> SplitCsvLine(std::string_view line);

// `text` as one cell of a CSV record the project writes: quoted when it holds a comma, a quote or
// a line break (RFC 4180), and made valid UTF-8 (EscapeInvalidUtf8), so a file name from the
// file system can neither split a record nor make the file unreadable as text.
std::string CsvCell(std::string_view text);

}  // namespace aeroasis
