#pragma once
// Typed reads of a JSON object's fields from outside data (summary.json files, campaign specs,
// downlink manifests): each names the field as the caller spells it in the error (`name`, e.g.
// "runs/7-oracle/summary.json: seed" or "m.json: selected[2].crc32"). A missing field is
// "<name>: missing"; a field of the wrong kind is "<name>: expected ..., got <what it holds>".
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

// The file's text parsed as one JSON object. Errors: unreadable, not JSON, not an object.
Result<nlohmann::json> ReadJsonObjectFile(const std::filesystem::path& path);

// j[key], whatever it holds.
Result<const nlohmann::json*> JsonField(const nlohmann::json& j, const char* key,
                                        const std::string& name);
// A string, empty allowed ("expected a string").
Result<std::string> JsonStringField(const nlohmann::json& j, const char* key,
                                    const std::string& name);
// A string that is not empty ("expected a non-empty string").
Result<std::string> JsonNonEmptyStringField(const nlohmann::json& j, const char* key,
                                            const std::string& name);
// "expected a whole number >= 0".
Result<std::uint64_t> JsonUnsignedField(const nlohmann::json& j, const char* key,
                                        const std::string& name);
// A whole number from `min` up to the largest int64 ("expected a whole number >= <min>").
Result<std::int64_t> JsonIntegerField(const nlohmann::json& j, const char* key,
                                      const std::string& name, std::int64_t min);
// "expected a finite number".
Result<double> JsonFiniteField(const nlohmann::json& j, const char* key, const std::string& name);
// "expected an array" (got: its type).
Result<const nlohmann::json*> JsonArrayField(const nlohmann::json& j, const char* key,
                                             const std::string& name);

}  // namespace aeroasis
