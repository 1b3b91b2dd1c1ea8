#include "aeroasis/core/atomic_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace aeroasis {

namespace fs = std::filesystem;

Status WriteFileAtomically(const std::string& path_name, const void* data, std::size_t size) {
  const fs::path path(path_name);
  const fs::path temp = fs::path(path).concat(".tmp");
  const std::string temp_name = temp.string();
  const int fd = ::open(temp_name.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Fail(fmt::format("{}: cannot create: {}", temp_name, std::strerror(errno)));
  }
  const auto* bytes = static_cast<const char*>(data);
  std::size_t written = 0;
  while (written < size) {
    const ssize_t n = ::write(fd, bytes + written, size - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string reason = n < 0 ? std::strerror(errno) : "no progress (disk full?)";
      ::close(fd);
      ::unlink(temp_name.c_str());
      return Fail(fmt::format("{}: write failed: {}", temp_name, reason));
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string reason = std::strerror(errno);
    ::unlink(temp_name.c_str());
    return Fail(fmt::format("{}: cannot flush to disk: {}", temp_name, reason));
  }
  std::error_code ec;
  fs::rename(temp, path, ec);
  if (ec) {
    const std::string reason = ec.message();  // before the clean-up below overwrites ec
    std::error_code ignored;
    fs::remove(temp, ignored);
    return Fail(fmt::format("{}: cannot rename from {}: {}", path.string(), temp_name, reason));
  }
  return Ok();
}

Status SyncDirectory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    return Fail(
        fmt::format("{}: cannot open the folder to sync it: {}", dir, std::strerror(errno)));
  }
  const int rc = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (rc != 0) {
    return Fail(fmt::format("{}: cannot sync the folder: {}", dir, std::strerror(error)));
  }
  return Ok();
}

}  // namespace aeroasis
