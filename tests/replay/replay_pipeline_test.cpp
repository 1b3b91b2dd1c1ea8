// The replay pipeline (replay/replay.hpp) as `aeroasis replay --gps-denied` runs it, over whole
// real flights (../shared/data/aerial), navigation only (--no-mosaic --no-terrain keeps each run
// to seconds); and its options' declarations.
//
// The requirement is a GPS-denied mean error <= 2 % of the distance flown on every flight with
// trustworthy GPS, imaging gaps included, every frame estimated. Each floor below is a stated
// margin over what bench/perception_ibme measured (bench/RESULTS.md, 2026-12-24), so a
// regression shows long before the requirement is broken; where the measurement itself is above
// the requirement the floor says so.
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <type_traits>
#include <variant>

#include "aeroasis/replay/replay.hpp"
#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

struct GpsDeniedRun {
  int frames = 0;
  double mean_pct = 0;  // mean error, % of the distance flown (summary.json's figure)
  int relocalized = 0;
};

GpsDeniedRun ReplayGpsDenied(const std::string& flight,
                             std::optional<int> leave_out_first = std::nullopt,
                             std::optional<int> leave_out_last = std::nullopt) {
  const testing::UniqueTempDir tmp("replay_pipeline");
  ReplayOptions o;
  o.flight_dir = testing::SharedDataPath("aerial/" + flight);
  o.out_dir = (tmp / "out").string();
  o.gps_denied = true;
  o.mosaic = false;
  o.terrain = false;
  o.leave_out_first = leave_out_first;
  o.leave_out_last = leave_out_last;
  auto result = ReplayFlight(o);
  GpsDeniedRun run;
  EXPECT_TRUE(result) << result.error().message;
  if (!result) return run;
  EXPECT_TRUE(result->errors.empty());
  EXPECT_TRUE(result->skipped.empty());
  run.frames = static_cast<int>(result->frames.size());
  run.mean_pct = result->summary["gps_error"]["mean_pct_of_distance"].get<double>();
  for (const ReplayFrame& f : result->frames) run.relocalized += f.report.relocalized ? 1 : 0;
  // GPS for the first two frames only.
  for (std::size_t i = 2; i < result->frames.size(); ++i) {
    EXPECT_FALSE(result->frames[i].report.gps_used) << i;
  }
  return run;
}

// Measured 0.29 % (bench/perception_ibme seneca_a); floor twice that.
TEST(ReplayPipeline, SenecaAGpsDeniedRealFlightWithinTwiceItsMeasuredError) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  const GpsDeniedRun run = ReplayGpsDenied("seneca_a");
  EXPECT_EQ(run.frames, 40);
  EXPECT_LT(run.mean_pct, 0.6);
}

// Seneca A without IMG_0499 .. IMG_0510: an 82 s gap, then back over ground imaged 2-3.5 minutes
// before; place recognition re-anchors the estimate. Measured 0.52 %; floor twice that.
TEST(ReplayPipeline, SenecaAWithAnImagingGapRealFlightRecoversWithinTwiceItsMeasuredError) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  const GpsDeniedRun run = ReplayGpsDenied("seneca_a", 25, 36);
  EXPECT_EQ(run.frames, 28);
  EXPECT_GE(run.relocalized, 1);
  EXPECT_LT(run.mean_pct, 1.04);
}

// Seven real gaps of 11-40 s; nothing was tuned on this flight. Measured 1.77 %, within 15 % of
// the requirement: the floor is the requirement itself.
TEST(ReplayPipeline, SenecaCWithSevenRealGapsRealFlightMeetsTheRequirement) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_c");
  const GpsDeniedRun run = ReplayGpsDenied("seneca_c");
  EXPECT_EQ(run.frames, 53);
  EXPECT_GE(run.relocalized, 1);
  EXPECT_LT(run.mean_pct, 2.0);
}

// A gimballed DJI camera with a compass 180 degrees wrong on its second line. Measured 1.37 %
// (twice that is past the requirement): the floor is the requirement.
TEST(ReplayPipeline, BrightonBeachGpsDeniedRealFlightMeetsTheRequirement) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  const GpsDeniedRun run = ReplayGpsDenied("brighton_beach");
  EXPECT_EQ(run.frames, 18);
  EXPECT_LT(run.mean_pct, 2.0);
}

TEST(ReplayPipeline, OptionsOutOfRangeAreRefusedNamingTheOption) {
  ReplayOptions o;
  o.flight_dir = "flight";
  o.out_dir = "out";
  ASSERT_TRUE(o.Validate());
  for (const Parameter<ReplayOptions>& p : ReplayOptions::Parameters().parameters()) {
    // Every option is described in the log line, an unset one as such.
    const std::string described = o.Describe();
    EXPECT_NE(described.find(std::string(p.name) + "="), std::string::npos) << p.name;
    if (!p.unset_meaning.empty()) {
      EXPECT_NE(described.find(std::string(p.name) + "=none"), std::string::npos) << described;
    }
    if (std::string(p.name).starts_with("leave_out")) continue;  // the pair is checked below
    ReplayOptions bad = o;
    std::visit(
        [&](auto member) {
          using Field = std::remove_reference_t<decltype(bad.*member)>;
          if constexpr (std::is_same_v<Field, std::optional<int>>) {
            bad.*member = static_cast<int>(p.range.min) - 1;
          } else if constexpr (std::is_same_v<Field, double> ||
                               std::is_same_v<Field, std::optional<double>>) {
            bad.*member = p.range.min - 1;
          } else {
            ADD_FAILURE() << p.name << ": a replay tunable of another type";
          }
        },
        p.member);
    const Status s = bad.Validate();
    ASSERT_FALSE(s) << p.name;
    EXPECT_NE(s.error().message.find(std::string(p.name)), std::string::npos) << s.error().message;
  }
  ReplayOptions half = o;
  half.leave_out_first = 3;
  ASSERT_FALSE(half.Validate());
  EXPECT_NE(half.Validate().error().message.find("leave_out_last"), std::string::npos);
  half.leave_out_last = 2;
  EXPECT_FALSE(half.Validate());
  half.leave_out_last = 5;
  EXPECT_TRUE(half.Validate());
  ReplayOptions no_flight = o;
  no_flight.flight_dir.clear();
  EXPECT_FALSE(no_flight.Validate());
}

}  // namespace
}  // namespace aeroasis
