#pragma once
// What the libFuzzer harnesses share. Each harness feeds the fuzzer's bytes to a parser's shipped
// entry point; a returned error is the expected answer to bad input, so only a crash, a sanitizer
// report, an escaped exception or a leak fails a run.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace aeroasis::fuzz {

inline std::string_view AsText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Writes the bytes to `path` (the readers under test that only take paths read them back).
inline void WriteBytes(const std::filesystem::path& path, const std::uint8_t* data,
                       std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) std::abort();  // the harness itself cannot work: not a finding about the parser
}

inline void WriteText(const std::filesystem::path& path, std::string_view text) {
  WriteBytes(path, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
}

// A folder of this process's own under $TMPDIR (scripts/fuzz.sh points it at /dev/shm), made once
// per harness process and reused by every input; removed when the process exits normally.
class ScratchFolder {
 public:
  explicit ScratchFolder(const std::string& name) {
    std::string pattern =
        (std::filesystem::temp_directory_path() / ("aeroasis-fuzz-" + name + "-XXXXXX")).string();
    if (mkdtemp(pattern.data()) == nullptr) std::abort();
    path_ = pattern;
  }
  ~ScratchFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace aeroasis::fuzz
