#include "aeroasis/core/parameters.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace aeroasis {
namespace {

struct LoopOptions {
  double rate_hz = 10;
  int retries = 3;
  bool verbose = false;
  std::optional<std::uint64_t> capacity_bytes;
  std::string label = "main";

  static const ParameterTable<LoopOptions>& Parameters() {
    static const ParameterTable<LoopOptions> table({
        {"rate_hz", &LoopOptions::rate_hz, ParameterRange::OpenClosed(0, 1000), "Hz",
         "how often the loop runs"},
        {"retries", &LoopOptions::retries, ParameterRange::Closed(0, 10), "", "tries after one"},
        {"verbose", &LoopOptions::verbose, {}, "", "log every pass"},
        {"capacity_bytes", &LoopOptions::capacity_bytes, ParameterRange::AtLeast(1), "bytes",
         "none: no limit"},
        {"label", &LoopOptions::label, {}, "", "the loop's name"},
    });
    return table;
  }
};

TEST(ParameterRange, OpenAndClosedEndsAreHonouredAndNamed) {
  const auto r = ParameterRange::OpenClosed(0, 1);
  EXPECT_FALSE(r.Contains(0));
  EXPECT_TRUE(r.Contains(1));
  EXPECT_TRUE(r.Contains(0.5));
  EXPECT_FALSE(r.Contains(1.0000001));
  EXPECT_EQ(r.Text(), "(0, 1]");
  EXPECT_EQ(ParameterRange::ClosedOpen(0, 1).Text(), "[0, 1)");
  EXPECT_FALSE(ParameterRange::ClosedOpen(0, 1).Contains(1));
  EXPECT_EQ(ParameterRange::Above(0).Text(), "> 0");
  EXPECT_EQ(ParameterRange::AtLeast(2).Text(), ">= 2");
  EXPECT_EQ(ParameterRange::Finite().Text(), "finite");
  EXPECT_FALSE(ParameterRange::Finite().Contains(std::nan("")));
  EXPECT_FALSE(ParameterRange::AtLeast(0).Contains(ParameterRange::kInfinity));
  const auto for_good = ParameterRange::AtLeast(0).WithInfinity();
  EXPECT_TRUE(for_good.Contains(ParameterRange::kInfinity));
  EXPECT_FALSE(for_good.Contains(-ParameterRange::kInfinity));
  EXPECT_FALSE(for_good.Contains(std::nan("")));
  EXPECT_EQ(for_good.Text(), ">= 0 or infinity");
  EXPECT_FALSE(ParameterRange::Closed(0, 1).WithInfinity().Contains(ParameterRange::kInfinity));
}

TEST(ParameterTable, ValidateNamesSourceFieldRangeUnitAndValue) {
  LoopOptions o;
  EXPECT_TRUE(LoopOptions::Parameters().Validate(o, "loop"));
  o.rate_hz = 0;
  auto s = LoopOptions::Parameters().Validate(o, "loop");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "loop.rate_hz: expected (0, 1000] Hz, got 0");
  o = {};
  o.retries = 11;
  s = LoopOptions::Parameters().Validate(o, "scenario.yaml: loop");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "scenario.yaml: loop.retries: expected [0, 10], got 11");
  o = {};
  o.capacity_bytes = 0;
  s = LoopOptions::Parameters().Validate(o, "loop");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "loop.capacity_bytes: expected >= 1 bytes, got 0");
  o.capacity_bytes.reset();  // unset: no limit
  EXPECT_TRUE(LoopOptions::Parameters().Validate(o, "loop"));
}

TEST(ParameterTable, DescribeGivesTheEffectiveValuesAndListTheDefaults) {
  LoopOptions o;
  o.rate_hz = 2.5;
  o.capacity_bytes = 1024;
  EXPECT_EQ(LoopOptions::Parameters().Describe(o),
            "rate_hz=2.5 retries=3 verbose=false capacity_bytes=1024 label='main'");
  const std::vector<ParameterInfo> list = LoopOptions::Parameters().List("loop");
  ASSERT_EQ(list.size(), 5u);
  EXPECT_EQ(list[0].name, "loop.rate_hz");
  EXPECT_EQ(list[0].default_value, "10");
  EXPECT_EQ(list[0].range, "(0, 1000]");
  EXPECT_EQ(list[0].unit, "Hz");
  EXPECT_EQ(list[0].description, "how often the loop runs");
  EXPECT_EQ(list[2].range, "");  // a flag has no range
  EXPECT_EQ(list[3].default_value, "none");
  const std::string table = ParameterTableMarkdown(list);
  EXPECT_NE(table.find("| `loop.rate_hz` | 10 | (0, 1000] | Hz | how often the loop runs |"),
            std::string::npos)
      << table;
}

// An optional parameter: unset by default, with its meaning; range and unit apply once it is set.
struct ClipOptions {
  std::optional<int> first_frame;
  std::optional<double> focal_px;

  static const ParameterTable<ClipOptions>& Parameters() {
    static const ParameterTable<ClipOptions> table({
        {"first_frame", &ClipOptions::first_frame, ParameterRange::Closed(0, 1000), "frame index",
         "where the clip starts", "the first recorded"},
        {"focal_px", &ClipOptions::focal_px, ParameterRange::Closed(1, 1e6), "px",
         "the focal length", "the camera's own"},
    });
    return table;
  }
};

TEST(ParameterTable, AnOptionalParameterIsUnsetByDefaultCheckedOnceSetAndListedWithItsMeaning) {
  ClipOptions o;
  EXPECT_TRUE(ClipOptions::Parameters().Validate(o, "clip"));
  EXPECT_EQ(ClipOptions::Parameters().Describe(o), "first_frame=none focal_px=none");
  o.first_frame = -1;
  auto s = ClipOptions::Parameters().Validate(o, "clip");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "clip.first_frame: expected [0, 1000] frame index, got -1");
  o.first_frame = 12;
  o.focal_px = 0.5;
  s = ClipOptions::Parameters().Validate(o, "clip");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "clip.focal_px: expected [1, 1000000] px, got 0.5");
  o.focal_px = 600;
  EXPECT_TRUE(ClipOptions::Parameters().Validate(o, "clip"));
  EXPECT_EQ(ClipOptions::Parameters().Describe(o), "first_frame=12 focal_px=600");
  const std::vector<ParameterInfo> list = ClipOptions::Parameters().List("");
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].default_value, "none");
  EXPECT_EQ(list[0].range, "[0, 1000]");
  EXPECT_EQ(list[0].unset_meaning, "the first recorded");
  EXPECT_NE(ParameterTableMarkdown(list).find(
                "| `first_frame` | none (the first recorded) | [0, 1000] | frame index | where the "
                "clip starts |"),
            std::string::npos)
      << ParameterTableMarkdown(list);
}

}  // namespace
}  // namespace aeroasis
