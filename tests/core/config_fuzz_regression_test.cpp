// Inputs the YAML fuzzers (fuzz/scenario_fuzzer.cpp, goals_fuzzer.cpp) found to abort a load;
// each must now be an error naming the file.
#include <gtest/gtest.h>

#include <string>

#include "aeroasis/core/config_reader.hpp"

namespace aeroasis {
namespace {

// A key that is a list or a mapping threw yaml-cpp's bad conversion out of the unknown-field
// check, after every field had been read. It is an error naming the file: at parse (a key is
// checked when the document is read) or, at the latest, when the document is finished.
TEST(ConfigReader, KeyThatIsAListOrMappingIsAnErrorNotAnAbort) {
  for (const std::string text :
       {"a: 1\n[b]: 2\n", "{a: 1, ? {b: 1} : 2}\n", "a: 1\nc: {[d]: 3}\n"}) {
    auto doc = ConfigDocument::Parse(text, "config.yaml");
    if (!doc) {
      EXPECT_EQ(doc.error().message.rfind("config.yaml: ", 0), 0u) << doc.error().message;
      continue;
    }
    const ConfigNode root = doc->Root();
    EXPECT_EQ(root.Number("a", 0, 10), 1.0);
    if (root.Has("c")) (void)root.Child("c");
    const Status status = doc->Finish();
    ASSERT_FALSE(status) << text;
    EXPECT_EQ(status.error().message.rfind("config.yaml: ", 0), 0u) << status.error().message;
  }
}

}  // namespace
}  // namespace aeroasis
