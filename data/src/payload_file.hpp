#pragma once
// Payload files of the product store: atomic durable writes, whole-file reads, CRC-32.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis::data_internal {

// CRC-32 (zlib's, the polynomial of gzip and PNG) of `bytes`.
std::uint32_t Crc32(std::span<const std::uint8_t> bytes);

// Writes `bytes` to dir/name so that the name appears only with the whole content: a temporary
// file beside it, then a rename. With `sync`, the temporary file is fsynced before the rename and
// the directory after it, so the file also survives a power cut once this returns.
Status WritePayloadFile(const std::filesystem::path& dir, const std::string& name,
                        std::span<const std::uint8_t> bytes, bool sync);

// Moves the file `from` into the folder `to_dir` under its own name, or NAME.1, NAME.2, ... when
// that is taken: atomically (one rename), never replacing a file. Returns where it went.
Result<std::filesystem::path> MoveWithoutReplacing(const std::filesystem::path& from,
                                                   const std::filesystem::path& to_dir);

// Reads the file `name` in the folder open as `dir_fd` into `bytes` (resized to fit, its capacity
// reused: a pass reads many payloads). `expected_size` is a hint that saves system calls when it
// is right; the file is read whole either way. Returns 0, or the errno of what failed (ENOENT:
// there is no such file).
int ReadFileAt(int dir_fd, const std::string& name, std::uint64_t expected_size,
               std::vector<std::uint8_t>* bytes);

}  // namespace aeroasis::data_internal
