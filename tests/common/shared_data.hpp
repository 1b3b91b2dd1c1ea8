#pragma once
// Access to the real data beside the checkout (../shared/data). A developer without it gets a
// skip; in CI (CI=true) the data is present, so a missing folder is a failure there, not a skip.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace aeroasis::testing {

inline std::string SharedDataPath(const std::string& relative) {
  return std::string(AEROASIS_SHARED_DATA_DIR) + "/" + relative;
}

inline bool RunningInCi() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

}  // namespace aeroasis::testing

// Use at the top of a test: skips (or fails in CI) when the shared data folder is missing.
#define AEROASIS_REQUIRE_SHARED_DATA(relative)                                                    \
  do {                                                                                            \
    if (!std::filesystem::exists(::aeroasis::testing::SharedDataPath(relative))) {                \
      if (::aeroasis::testing::RunningInCi()) {                                                   \
        FAIL() << "shared data missing in CI: " << ::aeroasis::testing::SharedDataPath(relative); \
      }                                                                                           \
      GTEST_SKIP() << "shared data not present: " << (relative);                                  \
    }                                                                                             \
  } while (0)
