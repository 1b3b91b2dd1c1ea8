#pragma once
// The one way the project turns JSON into text. nlohmann::json's dump() throws (type_error 316)
// on a string that is not UTF-8, which would abort a run after the mission has flown; here every
// string and key that is not UTF-8 is escaped with EscapeInvalidUtf8 (\xNN) first.
#include <nlohmann/json.hpp>
#include <string>

namespace aeroasis {

// `value` as JSON text (indent < 0: one line, as dump()).
std::string JsonText(const nlohmann::json& value, int indent = -1);

}  // namespace aeroasis
