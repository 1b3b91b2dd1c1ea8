#include "flight_folder.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

namespace aeroasis {

namespace fs = std::filesystem;

// The recording's camera is on a gimbal when its poses.csv carries gimbal angles (DJI).
bool HasGimbalColumns(const fs::path& directory) {
  std::ifstream in(directory / "poses.csv");
  std::string header;
  if (!in || !std::getline(in, header)) return false;
  return header.find("gimbal_pitch_deg") != std::string::npos;
}

// Whether the recorded yaw is the GPS course over ground (SenseFly: yaw equals gps_track_deg on
// every row): that heading is GPS, and must not stand in for a compass when GPS is denied.
bool YawIsGpsCourse(const fs::path& directory) {
  std::ifstream in(directory / "poses.csv");
  std::string line;
  if (!in || !std::getline(in, line)) return false;
  const auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::stringstream ss(text);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    return cells;
  };
  const std::vector<std::string> header = split(line);
  const auto column = [&](const char* name) -> std::optional<std::size_t> {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return i;
    }
    return std::nullopt;
  };
  const auto yaw = column("yaw");
  const auto track = column("gps_track_deg");
  if (!yaw || !track) return false;
  int rows = 0;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    if (cells.size() <= std::max(*yaw, *track)) continue;
    try {
      if (std::abs(std::stod(cells[*yaw]) - std::stod(cells[*track])) > 1e-3) return false;
    } catch (const std::exception&) {
      return false;  // an empty or malformed cell: not the same quantity
    }
    ++rows;
  }
  return rows > 0;
}

// Images in the folder that the flight does not list: with a poses.csv, a JPEG without a row has
// no pose, and cannot be navigated with; the user should hear of it, not find it missing.
std::vector<std::string> UnlistedImages(const RecordedFlight& flight) {
  std::set<std::string> listed;
  for (const auto& f : flight.frames) listed.insert(f.filename);
  std::vector<std::string> unlisted;
  std::error_code ec;
  for (fs::directory_iterator it(flight.directory, ec), end; !ec && it != end; it.increment(ec)) {
    std::string ext = it->path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if ((ext == ".jpg" || ext == ".jpeg") && !listed.count(it->path().filename().string())) {
      unlisted.push_back(it->path().filename().string());
    }
  }
  std::sort(unlisted.begin(), unlisted.end());
  return unlisted;
}

}  // namespace aeroasis
