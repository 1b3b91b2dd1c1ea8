#include "aeroasis/analysis/signature_library.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <string_view>
#include <system_error>
#include <utility>

namespace aeroasis {

// Defined in the generated EmbeddedSignatureTexts.cpp (core/embed_scenarios.cmake).
const std::vector<std::pair<std::string_view, std::string_view>>& EmbeddedSignatureTexts();

std::vector<std::string> EmbeddedSignatureSetNames() {
  std::vector<std::string> names;
  for (const auto& [name, text] : EmbeddedSignatureTexts()) names.emplace_back(name);
  std::sort(names.begin(), names.end());
  return names;
}

Result<SignatureSet> LoadSignatureSet(const std::string& name_or_path) {
  for (const auto& [name, text] : EmbeddedSignatureTexts()) {
    if (name == name_or_path) {
      return ParseSignatures(std::string(text), fmt::format("embedded:{}", name));
    }
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(name_or_path, ec)) {
    std::string known;
    for (const std::string& n : EmbeddedSignatureSetNames())
      known += (known.empty() ? "" : ", ") + n;
    return Fail(
        fmt::format("signatures '{}': not an embedded signature set ({}) nor a readable file",
                    name_or_path, known.empty() ? "none embedded" : known));
  }
  return LoadSignatures(name_or_path);
}

}  // namespace aeroasis
