#pragma once
// Text the program writes (JSON, HTML, CSV, logs) is valid UTF-8 whatever it read: identifiers
// from configuration are checked at load (FirstInvalidUtf8), and text that is merely echoed, such
// as a folder or file name from the file system, is escaped where it is written
// (EscapeInvalidUtf8, JsonText).
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace aeroasis {

// Byte offset of the first byte that is not part of a well-formed UTF-8 sequence (RFC 3629: no
// overlong forms, no surrogates, nothing above U+10FFFF); nullopt when all of `text` is UTF-8.
std::optional<std::size_t> FirstInvalidUtf8(std::string_view text);

// `text` with every well-formed UTF-8 sequence kept and every other byte written as the four
// characters \xNN (upper-case hex), so a name stays recognisable and the result is valid UTF-8.
// Valid text comes back unchanged.
std::string EscapeInvalidUtf8(std::string_view text);

}  // namespace aeroasis
