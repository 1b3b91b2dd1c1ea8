// The downlink manifest for a store of 100,000 products: the wall time of ProductStore::PlanPass
// (walk the queue, read back and checksum every selected payload, record the pass) plus the
// manifest's JSON, median over repeated passes, for budgets that select ~1%, ~10% and all of the
// store. Target: under 1 s for 100,000 products.
//
// Setup: 100,000 products with payloads of 64 to 2048 bytes (random content), values in steps of
// 0.1 (many ties), stored with PutBatch in batches of 5,000 and sync_payloads = false (no fsync
// per payload file; the catalog still commits with synchronous=FULL): a durable Put costs a few
// fsyncs (~10 ms on an ordinary disk), which would make the setup take a quarter of an hour.
// The store is then reopened with the default, durable options for the measurements; the passes
// are also timed without reading the payloads back, alternating with the default.
// Usage: data_downlink [products] [passes] [parent folder of the temporary store]
// (Removing 100,000 files at the end can take minutes on a disk mounted with `discard`.)
#include <fmt/format.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "aeroasis/core/statistics.hpp"
#include "aeroasis/data/downlink.hpp"
#include "aeroasis/data/product_store.hpp"

namespace {

using aeroasis::Median;

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// CPU time of this process (user + system), in ms: on a shared, loaded machine the wall time
// also counts waiting for a core.
double CpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

int Fail(const std::string& message) {
  fmt::print(stderr, "data_downlink: {}\n", message);
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  const int product_count = argc > 1 ? std::atoi(argv[1]) : 100'000;
  const int passes = argc > 2 ? std::atoi(argv[2]) : 7;
  const fs::path dir = (argc > 3 ? fs::path(argv[3]) : fs::temp_directory_path()) /
                       fmt::format("aeroasis_bench_store_{}", getpid());
  fs::remove_all(dir);

  std::uint64_t total_bytes = 0;
  {
    aeroasis::ProductStoreOptions fixture;
    fixture.sync_payloads = false;
    auto store = aeroasis::ProductStore::Open(dir.string(), fixture);
    if (!store) return Fail(store.error().message);
    std::mt19937_64 rng(7);
    std::uniform_int_distribution<int> size(64, 2048), value_tenths(0, 100), kind(0, 6),
        byte(0, 255);
    std::uniform_real_distribution<double> created(0, 36000);
    const auto start = Clock::now();
    constexpr int kBatch = 5000;
    std::vector<std::vector<std::uint8_t>> payloads(kBatch);
    std::vector<aeroasis::ProductToPut> batch;
    for (int first = 0; first < product_count; first += kBatch) {
      batch.clear();
      for (int i = first; i < std::min(product_count, first + kBatch); ++i) {
        auto& payload = payloads[static_cast<std::size_t>(i - first)];
        payload.resize(static_cast<std::size_t>(size(rng)));
        for (auto& b : payload) b = static_cast<std::uint8_t>(byte(rng));
        total_bytes += payload.size();
        aeroasis::DataProduct p;
        p.id = fmt::format("product-{:06d}", i);
        p.kind = static_cast<aeroasis::ProductKind>(kind(rng));
        p.value = value_tenths(rng) / 10.0;
        p.created_s = created(rng);
        p.provenance = "bench";
        batch.push_back({p, payload});
      }
      if (auto s = store->PutBatch(batch); !s) return Fail(s.error().message);
    }
    fmt::print(
        "setup: {} products, {:.1f} MB of payloads, stored in {:.1f} s (PutBatch of {}, "
        "no payload fsync)\n",
        product_count, total_bytes / 1e6, MsSince(start) / 1000, kBatch);
  }

  const auto open_start = Clock::now();
  auto store = aeroasis::ProductStore::Open(dir.string());
  if (!store) return Fail(store.error().message);
  fmt::print("reopen (durable options, orphan sweep over {} payload files): {:.0f} ms\n",
             product_count, MsSince(open_start));

  const auto queue_start = Clock::now();
  auto queue = store->Queue();
  if (!queue) return Fail(queue.error().message);
  fmt::print("full queue read ({} products in send order): {:.0f} ms\n", queue->size(),
             MsSince(queue_start));

  fmt::print("\n{:>12} {:>8} {:>11} {:>9} {:>12} {:>9} {:>8} {:>12}  (medians of {} passes)\n",
             "budget_bytes", "selected", "total_bytes", "deferred", "manifest_ms", "pass_ms",
             "json_ms", "manifest_cpu_ms", passes);
  for (const std::uint64_t budget :
       {std::uint64_t{1'000'000}, std::uint64_t{10'000'000}, total_bytes}) {
    std::vector<double> total_ms, pass_ms, json_ms, cpu_ms;
    aeroasis::DownlinkPass last;
    std::size_t json_bytes = 0;
    for (int i = 0; i < passes; ++i) {
      const double cpu_start = CpuMs();
      const auto start = Clock::now();
      auto pass = store->PlanPass(budget);
      if (!pass) return Fail(pass.error().message);
      pass_ms.push_back(MsSince(start));
      const auto json_start = Clock::now();
      const std::string json = aeroasis::ManifestToJson(*pass);
      json_ms.push_back(MsSince(json_start));
      total_ms.push_back(MsSince(start));
      cpu_ms.push_back(CpuMs() - cpu_start);
      json_bytes = json.size();
      last = std::move(*pass);
    }
    fmt::print("{:>12} {:>8} {:>11} {:>9} {:>12.1f} {:>9.1f} {:>8.1f} {:>12.1f}  ({:.0f} kB)\n",
               budget, last.selected.size(), last.total_bytes, last.deferred_count,
               Median(total_ms), Median(pass_ms), Median(json_ms), Median(cpu_ms),
               json_bytes / 1e3);
  }

  {
    // Where the time of a big pass goes: the same passes without reading back the payloads,
    // alternating with the default store's, so the two figures of a row saw the same machine.
    aeroasis::ProductStoreOptions no_verify;
    no_verify.verify_payloads_in_pass = false;
    auto unverified = aeroasis::ProductStore::Open(dir.string(), no_verify);
    if (!unverified) return Fail(unverified.error().message);
    for (const std::uint64_t budget : {std::uint64_t{10'000'000}, total_bytes}) {
      std::vector<double> total_ms, cpu_ms, default_ms;
      std::size_t selected = 0;
      for (int i = 0; i < passes; ++i) {
        const auto default_start = Clock::now();
        auto reference = store->PlanPass(budget);
        if (!reference) return Fail(reference.error().message);
        (void)aeroasis::ManifestToJson(*reference);
        default_ms.push_back(MsSince(default_start));
        const double cpu_start = CpuMs();
        const auto start = Clock::now();
        auto pass = unverified->PlanPass(budget);
        if (!pass) return Fail(pass.error().message);
        const std::string json = aeroasis::ManifestToJson(*pass);
        total_ms.push_back(MsSince(start));
        cpu_ms.push_back(CpuMs() - cpu_start);
        selected = pass->selected.size();
      }
      fmt::print(
          "{:>12} {:>8} {:>11} {:>9} {:>12.1f} {:>9} {:>8} {:>12.1f}  (payloads not read; "
          "the default store beside it: {:.1f} ms)\n",
          budget, selected, "", "", Median(total_ms), "", "", Median(cpu_ms), Median(default_ms));
    }
  }

  // Acknowledging a 10 MB pass, then re-prioritizing 1,000 products: the other two writes a
  // ground contact makes.
  auto pass = store->PlanPass(10'000'000);
  if (!pass) return Fail(pass.error().message);
  auto ack = aeroasis::ParseManifest(aeroasis::ManifestToJson(*pass), "bench");
  if (!ack) return Fail(ack.error().message);
  const auto ack_start = Clock::now();
  auto report = store->Acknowledge(*ack);
  if (!report) return Fail(report.error().message);
  fmt::print("\nack of a pass of {} products: {:.0f} ms\n", report->marked_sent,
             MsSince(ack_start));
  std::vector<aeroasis::ValueUpdate> updates;
  for (int i = 0; i < std::min(product_count, 1000); ++i) {
    updates.push_back({fmt::format("product-{:06d}", i * (product_count / 1000)), 5.05});
  }
  const auto update_start = Clock::now();
  if (auto s = store->SetValues(updates); !s) return Fail(s.error().message);
  fmt::print("re-prioritization of {} products (one transaction): {:.0f} ms\n", updates.size(),
             MsSince(update_start));
  const auto after_start = Clock::now();
  auto after = store->PlanPass(10'000'000);
  if (!after) return Fail(after.error().message);
  fmt::print("next 10 MB pass after the ack: {} products, {:.0f} ms\n", after->selected.size(),
             MsSince(after_start));

  store = aeroasis::Fail("closed");  // closes the catalog (a WAL checkpoint) before the cleanup
  const auto cleanup_start = Clock::now();
  std::error_code ec;
  fs::remove_all(dir, ec);
  fmt::print("cleanup (close, remove the store): {:.1f} s\n", MsSince(cleanup_start) / 1000);
  return 0;
}
