#pragma once
// A temporary folder of the test's own (mkdtemp under the system's temporary folder), removed
// with everything in it when the object goes: two runs of the suite on one machine never share
// a path.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <string>

namespace aeroasis::testing {

class UniqueTempDir {
 public:
  // `label` goes into the folder's name, to say whose it is.
  explicit UniqueTempDir(const std::string& label = "test") {
    std::string pattern =
        (std::filesystem::temp_directory_path() / ("aeroasis_" + label + "_XXXXXX")).string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      ADD_FAILURE() << "cannot create a temporary folder from " << pattern;
    }
    path_ = pattern;
  }
  ~UniqueTempDir() {
    if (keep_) return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  UniqueTempDir(const UniqueTempDir&) = delete;
  UniqueTempDir& operator=(const UniqueTempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
  // The path of `name` in the folder, as the text a command line or an API takes.
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  std::string str() const { return path_.string(); }
  // Leaves the folder when the object goes: a failed test's outputs, kept for inspection.
  void Keep() { keep_ = true; }

 private:
  std::filesystem::path path_;
  bool keep_ = false;
};

}  // namespace aeroasis::testing
