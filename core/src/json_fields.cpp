#include "aeroasis/core/json_fields.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/read_file.hpp"

namespace aeroasis {

Result<nlohmann::json> ReadJsonObjectFile(const std::filesystem::path& path) {
  auto text = ReadWholeFile(path.string());
  if (!text) return tl::unexpected(text.error());
  nlohmann::json j = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return Fail(fmt::format("{}: not valid JSON", path.string()));
  if (!j.is_object()) return Fail(fmt::format("{}: expected a JSON object", path.string()));
  return j;
}

namespace {

tl::unexpected<Error> Expected(const std::string& name, const char* what,
                               const nlohmann::json& got) {
  return Fail(fmt::format("{}: expected {}, got {}", name, what, JsonText(got)));
}

}  // namespace

Result<const nlohmann::json*> JsonField(const nlohmann::json& j, const char* key,
                                        const std::string& name) {
  const auto it = j.find(key);
  if (it == j.end()) return Fail(fmt::format("{}: missing", name));
  return &*it;
}

Result<std::string> JsonStringField(const nlohmann::json& j, const char* key,
                                    const std::string& name) {
  auto field = JsonField(j, key, name);
  if (!field) return tl::unexpected(field.error());
  if (!(*field)->is_string()) return Expected(name, "a string", **field);
  return (*field)->get<std::string>();
}

Result<std::string> JsonNonEmptyStringField(const nlohmann::json& j, const char* key,
                                            const std::string& name) {
  auto field = JsonField(j, key, name);
  if (!field) return tl::unexpected(field.error());
  if (!(*field)->is_string() || (*field)->get<std::string>().empty()) {
    return Expected(name, "a non-empty string", **field);
  }
  return (*field)->get<std::string>();
}

Result<std::uint64_t> JsonUnsignedField(const nlohmann::json& j, const char* key,
                                        const std::string& name) {
  auto field = JsonField(j, key, name);
  if (!field) return tl::unexpected(field.error());
  if (!(*field)->is_number_unsigned()) return Expected(name, "a whole number >= 0", **field);
  return (*field)->get<std::uint64_t>();
}

Result<std::int64_t> JsonIntegerField(const nlohmann::json& j, const char* key,
                                      const std::string& name, std::int64_t min) {
  auto field = JsonField(j, key, name);
  if (!field) return tl::unexpected(field.error());
  const nlohmann::json& v = **field;
  const bool whole = (v.is_number_unsigned() &&
                      v.get<std::uint64_t>() <=
                          static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) ||
                     (v.is_number_integer() && !v.is_number_unsigned());
  if (!whole || v.get<std::int64_t>() < min) {
    return Fail(fmt::format("{}: expected a whole number >= {}, got {}", name, min, JsonText(v)));
  }
  return v.get<std::int64_t>();
}

Result<double> JsonFiniteField(const nlohmann::json& j, const char* key, const std::string& name) {
  auto field = JsonField(j, key, name);
  if (!field) return tl::unexpected(field.error());
  if (!(*field)->is_number() || !std::isfinite((*field)->get<double>())) {
    return Expected(name, "a finite number", **field);
  }
  return (*field)->get<double>();
}

Result<const nlohmann::json*> JsonArrayField(const nlohmann::json& j, const char* key,
                                             const std::string& name) {
  auto field = JsonField(j, key, name);
  if (!field) return field;
  if (!(*field)->is_array()) {
    return Fail(fmt::format("{}: expected an array, got {}", name, (*field)->type_name()));
  }
  return field;
}

}  // namespace aeroasis
