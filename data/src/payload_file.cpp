#include "payload_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

#include "aeroasis/core/atomic_file.hpp"

namespace aeroasis::data_internal {

namespace fs = std::filesystem;

std::uint32_t Crc32(std::span<const std::uint8_t> bytes) {
  return static_cast<std::uint32_t>(
      crc32_z(crc32_z(0L, Z_NULL, 0), bytes.data(), static_cast<z_size_t>(bytes.size())));
}

Status WritePayloadFile(const fs::path& dir, const std::string& name,
                        std::span<const std::uint8_t> bytes, bool sync) {
  const fs::path path = dir / name;
  if (sync) {
    // Temp file, fsync, rename (core's atomic write), then the folder entry.
    if (auto s = WriteFileAtomically(path.string(), bytes.data(), bytes.size()); !s) return s;
    return SyncDirectory(dir);
  }
  const fs::path temp = fs::path(path).concat(".tmp");
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    if (!out.flush()) return Fail(fmt::format("{}: write failed", temp.string()));
  }
  std::error_code ec;
  fs::rename(temp, path, ec);
  if (ec) {
    const std::string reason = ec.message();  // before the clean-up below overwrites ec
    std::error_code ignored;
    fs::remove(temp, ignored);
    return Fail(fmt::format("{}: cannot rename from {}: {}", path.string(), temp.string(), reason));
  }
  return Ok();
}

Result<fs::path> MoveWithoutReplacing(const fs::path& from, const fs::path& to_dir) {
  const std::string name = from.filename().string();
  for (int n = 0; n < 1000; ++n) {
    const fs::path to = to_dir / (n == 0 ? name : fmt::format("{}.{}", name, n));
    // RENAME_NOREPLACE fails with EEXIST rather than replacing; a file system without it gets a
    // hard link (which also refuses an existing name) and an unlink of the old name.
    int rc = ::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE);
    if (rc != 0 && (errno == EINVAL || errno == ENOSYS)) {
      rc = ::link(from.c_str(), to.c_str());
      if (rc == 0 && ::unlink(from.c_str()) != 0) {
        return Fail(fmt::format("{}: moved to {} but cannot remove the old name: {}", from.string(),
                                to.string(), std::strerror(errno)));
      }
    }
    if (rc == 0) return to;
    if (errno != EEXIST) {
      return Fail(fmt::format("{}: cannot move to {}: {}", from.string(), to.string(),
                              std::strerror(errno)));
    }
  }
  return Fail(
      fmt::format("{}: cannot move into {}: 1000 names taken", from.string(), to_dir.string()));
}

int ReadFileAt(int dir_fd, const std::string& name, std::uint64_t expected_size,
               std::vector<std::uint8_t>* bytes) {
  const int fd = ::openat(dir_fd, name.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errno;
  // Ask for one byte more than expected: a read of a regular file that comes back with exactly
  // the expected size has met the end, so the usual case is open, one read, close.
  bytes->resize(static_cast<std::size_t>(expected_size) + 1);
  std::size_t size = 0;
  for (;;) {
    if (size == bytes->size()) bytes->resize(bytes->size() * 2);
    const ssize_t n = ::read(fd, bytes->data() + size, bytes->size() - size);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int error = errno;
      ::close(fd);
      return error;
    }
    size += static_cast<std::size_t>(n);
    if (n == 0 || size == expected_size) break;
  }
  ::close(fd);
  bytes->resize(size);
  return 0;
}

}  // namespace aeroasis::data_internal
