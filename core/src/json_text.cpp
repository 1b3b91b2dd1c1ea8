#include "aeroasis/core/json_text.hpp"

#include "aeroasis/core/utf8.hpp"

namespace aeroasis {
namespace {

nlohmann::json Escaped(const nlohmann::json& value) {
  if (value.is_string()) return EscapeInvalidUtf8(value.get_ref<const std::string&>());
  if (value.is_array()) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& item : value) out.push_back(Escaped(item));
    return out;
  }
  if (value.is_object()) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [key, item] : value.items()) out[EscapeInvalidUtf8(key)] = Escaped(item);
    return out;
  }
  return value;
}

}  // namespace

std::string JsonText(const nlohmann::json& value, int indent) {
  try {
    return value.dump(indent);
  } catch (const nlohmann::json::type_error&) {
    // Only invalid UTF-8 makes dump() throw; the copy is made on that rare path alone.
    return Escaped(value).dump(indent);
  }
}

}  // namespace aeroasis
