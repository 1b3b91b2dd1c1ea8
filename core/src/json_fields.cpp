#include "aeroasis/core/json_fields.hpp"

#include <fmt/format.h>

#include <cmath>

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

Result<std::string> JsonStringField(const nlohmann::json& j, const char* key,
                                    const std::string& name) {
  if (!j.contains(key) || !j[key].is_string()) {
    return Fail(fmt::format("{}: expected a string", name));
  }
  return j[key].get<std::string>();
}

Result<std::uint64_t> JsonUnsignedField(const nlohmann::json& j, const char* key,
                                        const std::string& name) {
  if (!j.contains(key) || !j[key].is_number_unsigned()) {
    return Fail(fmt::format("{}: expected a whole number >= 0", name));
  }
  return j[key].get<std::uint64_t>();
}

Result<double> JsonFiniteField(const nlohmann::json& j, const char* key, const std::string& name) {
  if (!j.contains(key) || !j[key].is_number() || !std::isfinite(j[key].get<double>())) {
    return Fail(fmt::format("{}: expected a finite number", name));
  }
  return j[key].get<double>();
}

}  // namespace aeroasis
