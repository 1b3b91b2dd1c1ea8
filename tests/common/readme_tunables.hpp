#pragma once
// A module README's tunables table is the declarations' listing (ParameterTableMarkdown), so the
// README cannot drift from the code: a changed default, range, unit or description fails here,
// and the message gives the table to paste.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/core/parameters.hpp"

namespace aeroasis::testing {

// AEROASIS_SOURCE_DIR is defined for each suite's tunables_readme_test.cpp (tests/CMakeLists.txt).
inline void ExpectReadmeListsTunables(const std::string& module,
                                      const std::vector<ParameterInfo>& parameters) {
  const std::string path = std::string(AEROASIS_SOURCE_DIR) + "/" + module + "/README.md";
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot read " << path;
  std::stringstream text;
  text << in.rdbuf();
  const std::string table = ParameterTableMarkdown(parameters);
  EXPECT_NE(text.str().find(table), std::string::npos)
      << path << " does not list the declared tunables; its table should read:\n"
      << table;
}

}  // namespace aeroasis::testing
