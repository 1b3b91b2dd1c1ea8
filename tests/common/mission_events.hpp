#pragma once
// Reading what a mission wrote, for tests: events.jsonl (one JSON object a line) and JSON files.
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace aeroasis::testing {

inline std::vector<nlohmann::json> ReadEvents(const std::filesystem::path& file) {
  std::vector<nlohmann::json> events;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) events.push_back(nlohmann::json::parse(line));
  return events;
}

inline nlohmann::json ReadJsonFile(const std::filesystem::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

}  // namespace aeroasis::testing
