// Inputs the manifest fuzzer (fuzz/manifest_fuzzer.cpp) found to abort `downlink ack`; each must
// now be an error naming the file.
#include <gtest/gtest.h>

#include <string>

#include "aeroasis/data/downlink.hpp"

namespace aeroasis {
namespace {

// nlohmann reports a number beyond a double's range as out_of_range, not parse_error.
TEST(DownlinkManifest, NumberBeyondADoublesRangeIsAnErrorNotAnAbort) {
  for (const std::string text : {
           R"({"format": 1e400, "store_id": "s", "pass": 1, "selected": []})",
           R"({"store_id": "s", "pass": 1, "selected": [{"id": "p1", "bytes": -1e999}]})",
       }) {
    const auto ack = ParseManifest(text, "manifest.json");
    ASSERT_FALSE(ack) << text;
    EXPECT_NE(ack.error().message.find("manifest.json"), std::string::npos) << ack.error().message;
    EXPECT_NE(ack.error().message.find("number overflow"), std::string::npos)
        << ack.error().message;
  }
}

}  // namespace
}  // namespace aeroasis
