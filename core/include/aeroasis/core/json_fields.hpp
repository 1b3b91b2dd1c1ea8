#pragma once
// Typed reads of a JSON object's fields from outside data (summary.json files, campaign specs):
// each names the field as the caller spells it in the error (`name`, e.g. "runs/7-oracle/
// summary.json: seed" or "summary.json: onboard_requests[2].kind").
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

// The file's text parsed as one JSON object. Errors: unreadable, not JSON, not an object.
Result<nlohmann::json> ReadJsonObjectFile(const std::filesystem::path& path);

// j[key]; errors "<name>: expected a string" / "... a whole number >= 0" / "... a finite number".
Result<std::string> JsonStringField(const nlohmann::json& j, const char* key,
                                    const std::string& name);
Result<std::uint64_t> JsonUnsignedField(const nlohmann::json& j, const char* key,
                                        const std::string& name);
Result<double> JsonFiniteField(const nlohmann::json& j, const char* key, const std::string& name);

}  // namespace aeroasis
