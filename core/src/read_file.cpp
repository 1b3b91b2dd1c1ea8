#include "aeroasis/core/read_file.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace aeroasis {

Result<std::string> ReadWholeFile(const std::string& path) {
  std::error_code ec;
  // An ifstream opens a folder without complaint and then reads nothing, which a parser would
  // report as an empty or malformed file.
  if (std::filesystem::is_directory(path, ec)) {
    return Fail(fmt::format("{}: is a folder, expected a file", path));
  }
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Fail(fmt::format("{}: cannot open: {}", path,
                            errno != 0 ? std::strerror(errno) : "unknown reason"));
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return Fail(fmt::format("{}: read error", path));
  return buffer.str();
}

}  // namespace aeroasis
