// The store under SIGKILL (the harness is in store_crash_harness.hpp; bench/data_crash_stress
// runs it for 1,000 kills): a forked writer is killed at seeded random moments, the store is
// reopened as a restarted process would, and every reported product must be there with its exact
// payload, nothing twice, no row without its payload, no file left over or quarantined, and the
// catalog must pass PRAGMA integrity_check.
#include <gtest/gtest.h>

#include <cstdio>
#include <set>
#include <string>

#include "aeroasis/core/random.hpp"
#include "data/store_crash_harness.hpp"
#include "data/store_test_util.hpp"

namespace aeroasis {
namespace {

namespace crash = testing::crash;

constexpr int kKills = 40;
constexpr int kMaxPayloadBytes = 48 * 1024;

class StoreCrashTest : public testing::StoreTest {};

TEST_F(StoreCrashTest, EveryReportedProductSurvivesSigkillAtRandomMoments) {
  Rng rng(20240611);
  std::set<int> reported;
  int next_k = 0;
  int kills_mid_run = 0;
  std::int64_t interrupted = 0;
  for (int run = 0; run < kKills; ++run) {
    // Mostly anywhere in a run of a few Puts, counted from the writer's first report so that a
    // loaded machine, slow to open the store, does not turn them into kills at the start; now
    // and then right at the start (while opening, and in run 0 while the store is being made).
    // (A durable Put takes a few fsyncs: a few ms here, 10 to 20 ms on an ordinary disk.)
    const bool at_start = run % 8 == 0;
    const double delay_ms = at_start ? rng.Uniform(0, 5) : rng.Uniform(0, 100);
    const crash::Kill kill = crash::RunWriterAndKill(
        store_dir(), next_k, Mix64(static_cast<std::uint64_t>(run)), delay_ms, kMaxPayloadBytes,
        at_start ? crash::KillFrom::kFork : crash::KillFrom::kFirstReport);
    ASSERT_TRUE(kill.error.empty()) << kill.error;
    ASSERT_TRUE(kill.by_sigkill) << "the writer stopped by itself (exit " << kill.exit_status
                                 << ") in run " << run;
    for (const int k : kill.reported) {
      EXPECT_FALSE(reported.count(k)) << "reported twice: " << k;
      reported.insert(k);
      next_k = std::max(next_k, k + 1);
    }
    if (!kill.reported.empty()) ++kills_mid_run;

    // The restart.
    const crash::RestartFindings f =
        crash::CheckAfterRestart(store_dir(), reported, next_k, kMaxPayloadBytes);
    ASSERT_TRUE(f.open_error.empty()) << "run " << run << ": " << f.open_error;
    EXPECT_EQ(f.integrity, "ok") << "run " << run;
    for (const auto& id : f.lost) ADD_FAILURE() << "run " << run << ": reported " << id << " lost";
    for (const auto& id : f.duplicated) ADD_FAILURE() << "run " << run << ": " << id << " twice";
    for (const auto& bad : f.bad_payload) ADD_FAILURE() << "run " << run << ": " << bad;
    for (const auto& id : f.unexpected) ADD_FAILURE() << "run " << run << ": unexpected " << id;
    EXPECT_TRUE(f.orphans.empty()) << "run " << run << ": Open left a leftover";
    // What a killed Put leaves is recognized as the store's own (its name pending), never taken
    // for somebody else's file.
    EXPECT_TRUE(f.quarantined.empty()) << "run " << run << ": a leftover quarantined";
    interrupted += f.interrupted_puts_cleaned;
  }
  RecordProperty("kills", kKills);
  RecordProperty("reported_products", static_cast<int>(reported.size()));
  std::printf(
      "[ info ] %d kills, %d of them after at least one Put; %zu products reported; %lld "
      "interrupted Puts cleaned up\n",
      kKills, kills_mid_run, reported.size(), static_cast<long long>(interrupted));
  EXPECT_GT(kills_mid_run, kKills / 2) << "most kills should land mid-run, after some Puts";
  EXPECT_GT(reported.size(), static_cast<std::size_t>(kKills));
}

}  // namespace
}  // namespace aeroasis
