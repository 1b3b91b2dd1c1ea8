#pragma once
// A valid input with one edit, for the tests that check what a reader says of a bad field.
#include <gtest/gtest.h>

#include <string>

namespace aeroasis::testing {

// `text` with its first `from` replaced by `to`; a `from` that is not there fails the test.
inline std::string EditedText(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos == std::string::npos) return text;
  return text.replace(pos, from.size(), to);
}

}  // namespace aeroasis::testing
