// 1,000 SIGKILLs of a product-store writer, 0 products lost or duplicated (the target).
// Each kill: fork a writer that stores products (and re-prioritizes, draws passes, acknowledges),
// report each product Put said was stored through a pipe, SIGKILL it at a seeded random moment,
// reopen the store as a restarted process would and check it (tests/data/store_crash_harness.hpp,
// the harness the SIGKILL test uses): every reported product there with the exact bytes written,
// none twice, no row without its payload, no file left over or quarantined, integrity "ok".
// The store is started afresh every 50 kills (so each check reads a bounded store, and more kills
// land while a store is being made).
// Usage: data_crash_stress [kills=1000] [seed=17] [parent folder of the temporary stores]
#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include "aeroasis/core/random.hpp"
#include "data/store_crash_harness.hpp"

namespace {

namespace fs = std::filesystem;
namespace crash = aeroasis::testing::crash;

constexpr int kKillsPerStore = 50;
constexpr int kMaxPayloadBytes = 48 * 1024;

}  // namespace

int main(int argc, char** argv) {
  const int kills = argc > 1 ? std::atoi(argv[1]) : 1000;
  const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 17;
  const fs::path parent = argc > 3 ? fs::path(argv[3]) : fs::temp_directory_path();
  if (kills < 1) {
    fmt::print(stderr, "data_crash_stress: kills: expected a whole number >= 1\n");
    return 2;
  }
  const fs::path root = parent / fmt::format("aeroasis_crash_stress_{}", ::getpid());
  fs::remove_all(root);
  aeroasis::Rng rng(seed);

  std::int64_t reported_total = 0, lost = 0, duplicated = 0, bad_payloads = 0, unexpected = 0;
  std::int64_t leftovers = 0, quarantined = 0, integrity_failures = 0, open_failures = 0;
  std::int64_t interrupted = 0, self_stopped = 0, kills_mid_run = 0;
  std::set<int> reported;
  int next_k = 0;
  std::string store;
  for (int i = 0; i < kills; ++i) {
    if (i % kKillsPerStore == 0) {
      if (!store.empty()) fs::remove_all(store);
      store = (root / fmt::format("store-{:04d}", i / kKillsPerStore)).string();
      reported.clear();
      next_k = 0;
    }
    // Mostly anywhere in a run of a few Puts; one in eight right at the start (while opening, or
    // making the store).
    const double delay_ms = i % 8 == 0 ? rng.Uniform(0, 5) : rng.Uniform(5, 250);
    const crash::Kill kill = crash::RunWriterAndKill(
        store, next_k, aeroasis::Mix64(seed + static_cast<std::uint64_t>(i)), delay_ms,
        kMaxPayloadBytes);
    if (!kill.error.empty()) {
      fmt::print(stderr, "data_crash_stress: {}\n", kill.error);
      return 1;
    }
    if (!kill.by_sigkill) {
      ++self_stopped;
      fmt::print("kill {}: the writer stopped by itself (exit {})\n", i, kill.exit_status);
    }
    for (const int k : kill.reported) {
      if (!reported.insert(k).second) ++duplicated;  // reported twice
      next_k = std::max(next_k, k + 1);
    }
    reported_total += static_cast<std::int64_t>(kill.reported.size());
    if (!kill.reported.empty()) ++kills_mid_run;

    const crash::RestartFindings f =
        crash::CheckAfterRestart(store, reported, next_k, kMaxPayloadBytes);
    if (!f.open_error.empty()) {
      ++open_failures;
      fmt::print("kill {}: cannot reopen: {}\n", i, f.open_error);
      continue;
    }
    if (!f.ok()) {
      fmt::print(
          "kill {}: integrity {}, {} lost, {} twice, {} bad payloads, {} unexpected, {} left "
          "over, {} quarantined\n",
          i, f.integrity, f.lost.size(), f.duplicated.size(), f.bad_payload.size(),
          f.unexpected.size(), f.orphans.size(), f.quarantined.size());
    }
    integrity_failures += f.integrity == "ok" ? 0 : 1;
    lost += static_cast<std::int64_t>(f.lost.size());
    duplicated += static_cast<std::int64_t>(f.duplicated.size());
    bad_payloads += static_cast<std::int64_t>(f.bad_payload.size());
    unexpected += static_cast<std::int64_t>(f.unexpected.size());
    leftovers += static_cast<std::int64_t>(f.orphans.size());
    quarantined += static_cast<std::int64_t>(f.quarantined.size());
    interrupted += f.interrupted_puts_cleaned;
    if ((i + 1) % 100 == 0) fmt::print("{} kills done\n", i + 1);
  }
  fs::remove_all(root);

  const auto row = [](const char* what, std::int64_t value, const char* target, bool pass) {
    fmt::print("{:<48} {:>8}   target {:<6} {}\n", what, value, target, pass ? "PASS" : "FAIL");
    return pass;
  };
  fmt::print("\ndata_crash_stress: {} SIGKILLs (seed {}), {} of them after at least one Put\n",
             kills, seed, kills_mid_run);
  fmt::print("{:<48} {:>8}\n", "products reported stored before a kill", reported_total);
  fmt::print("{:<48} {:>8}\n", "interrupted Puts cleaned up at reopen", interrupted);
  bool pass = true;
  pass &= row("kills that landed (writer still running)", kills - self_stopped, "all",
              self_stopped == 0);
  pass &= row("products lost", lost, "0", lost == 0);
  pass &= row("products duplicated", duplicated, "0", duplicated == 0);
  pass &= row("payloads missing, corrupt or not as written", bad_payloads, "0", bad_payloads == 0);
  pass &= row("products stored but never reported (beyond 1)", unexpected, "0", unexpected == 0);
  pass &= row("payload files left over after reopen", leftovers, "0", leftovers == 0);
  pass &= row("leftovers quarantined as someone else's", quarantined, "0", quarantined == 0);
  pass &= row("reopen failures", open_failures, "0", open_failures == 0);
  pass &= row("integrity_check failures", integrity_failures, "0", integrity_failures == 0);
  fmt::print("{}\n", pass ? "PASS" : "FAIL");
  return pass ? 0 : 1;
}
