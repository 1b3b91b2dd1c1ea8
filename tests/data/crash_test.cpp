// The store under SIGKILL: a forked writer stores products in a loop and reports, through a pipe,
// each id Put said was stored; the test kills it at seeded random moments, reopens the store the
// way a restarted process would, and checks that every reported product is there with its exact
// payload, that nothing is stored twice, that no row lacks its payload, and that the catalog
// passes PRAGMA integrity_check. The writer also re-prioritizes, draws passes and acknowledges
// them, so kills land inside every kind of write.
//
// A SIGKILL loses nothing the kernel already has, so this checks the order of operations and
// SQLite's transactions; the fsyncs (what a power cut needs) are not exercised here.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "aeroasis/data/product_store.hpp"
#include "data/store_test_util.hpp"

namespace aeroasis {
namespace {

constexpr int kKills = 40;

std::string IdOf(int k) {
  char id[32];
  std::snprintf(id, sizeof id, "product-%05d", k);
  return id;
}

// Product k's payload: its size and content follow from k alone, so the test knows what to expect.
std::string PayloadOf(int k) {
  Rng rng(Mix64(static_cast<std::uint64_t>(k)));
  std::string payload(static_cast<std::size_t>(rng.UniformInt(1, 48 * 1024)), '\0');
  for (char& c : payload) c = static_cast<char>(rng.UniformInt(0, 255));
  return payload;
}

void Report(int fd, int k) {
  const std::string line = std::to_string(k) + "\n";
  if (::write(fd, line.data(), line.size()) != static_cast<ssize_t>(line.size())) ::_exit(5);
}

// The writer: runs until killed. Product ids go up from `first_k`; a Put refused because the id
// is already there (a previous writer stored it and was killed before reporting) counts as stored.
[[noreturn]] void Writer(const std::string& dir, int fd, int first_k, std::uint64_t seed) {
  auto store = ProductStore::Open(dir);
  if (!store) ::_exit(3);
  Rng rng(seed);
  for (int k = first_k;; ++k) {
    DataProduct p = testing::MakeProduct(IdOf(k), rng.Uniform(0, 10), k);
    const std::string payload = PayloadOf(k);
    if (!store->Put(p, payload) && !store->Get(p.id)) ::_exit(4);
    Report(fd, k);
    if (k % 3 == 0 && k > 0) (void)store->SetValue(IdOf(k - 1), rng.Uniform(0, 10));
    if (k % 5 == 0) {
      auto pass = store->PlanPass(64 * 1024);
      if (pass && !pass->selected.empty()) {
        DownlinkAck ack{"in-test", *pass};
        ack.manifest.selected.resize(1);  // the ground received the first product
        (void)store->Acknowledge(ack);
      }
    }
  }
}

// Reads what the pipe has until `deadline`.
void ReadReportsUntil(int fd, std::chrono::steady_clock::time_point deadline, std::string* text) {
  char buffer[4096];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return;
    pollfd pfd{fd, POLLIN, 0};
    const int ready = ::poll(&pfd, 1, static_cast<int>(left.count()));
    if (ready == 0) return;  // deadline
    if (ready < 0) continue;
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n <= 0) return;  // EOF: the writer is gone
    text->append(buffer, static_cast<std::size_t>(n));
  }
}

// Reads the rest, to EOF (the writer is dead).
void DrainReports(int fd, std::string* text) {
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n <= 0) return;  // EOF: the writer is gone
    text->append(buffer, static_cast<std::size_t>(n));
  }
}

class StoreCrashTest : public testing::StoreTest {};

TEST_F(StoreCrashTest, EveryReportedProductSurvivesSigkillAtRandomMoments) {
  Rng rng(20240611);
  std::set<int> reported;
  int next_k = 0;
  int kills_mid_run = 0;
  for (int run = 0; run < kKills; ++run) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    // Mostly anywhere in a run of a few Puts; now and then right at the start (while opening,
    // and in run 0 while the store is being made).
    // (A durable Put takes a few fsyncs: about 10 to 20 ms on an ordinary disk.)
    const double delay_ms = run % 8 == 0 ? rng.Uniform(0, 5) : rng.Uniform(5, 250);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      Writer(store_dir(), fds[1], next_k, Mix64(static_cast<std::uint64_t>(run)));
    }
    ::close(fds[1]);
    std::string text;
    ReadReportsUntil(fds[0],
                     std::chrono::steady_clock::now() +
                         std::chrono::microseconds(static_cast<int>(delay_ms * 1000)),
                     &text);
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "the writer stopped by itself (exit " << WEXITSTATUS(status) << ") in run " << run;
    DrainReports(fds[0], &text);  // what it wrote before it died
    ::close(fds[0]);
    std::size_t start = 0;
    int in_run = 0;
    for (std::size_t end; (end = text.find('\n', start)) != std::string::npos; start = end + 1) {
      const int k = std::stoi(text.substr(start, end - start));
      EXPECT_FALSE(reported.count(k)) << "reported twice: " << k;
      reported.insert(k);
      next_k = std::max(next_k, k + 1);
      ++in_run;
    }
    if (in_run > 0) ++kills_mid_run;

    // The restart.
    auto store = ProductStore::Open(store_dir());
    ASSERT_TRUE(store) << "run " << run << ": " << store.error().message;
    auto check = store->Check();
    ASSERT_TRUE(check) << check.error().message;
    EXPECT_EQ(check->integrity, "ok") << "run " << run;
    for (const auto& bad : check->bad_payloads) {
      ADD_FAILURE() << "run " << run << ": " << bad.file << ": " << bad.id << ": " << bad.reason;
    }
    EXPECT_TRUE(check->orphan_files.empty()) << "run " << run << ": Open removed the orphans";
    // What a killed Put leaves is recognized as the store's own (its name pending), never taken
    // for somebody else's file.
    EXPECT_TRUE(check->quarantined_files.empty()) << "run " << run << ": a leftover quarantined";
    const std::vector<std::string> ids = store->Ids().value();
    const std::set<std::string> stored(ids.begin(), ids.end());
    EXPECT_EQ(stored.size(), ids.size()) << "run " << run << ": a product stored twice";
    for (int k : reported) {
      ASSERT_TRUE(stored.count(IdOf(k))) << "run " << run << ": reported " << IdOf(k) << " lost";
    }
    // Only the product in flight when the writer died may be there unreported.
    for (const auto& id : ids) {
      const int k = std::stoi(id.substr(8));
      if (!reported.count(k)) {
        EXPECT_EQ(k, next_k) << "run " << run << ": unexpected " << id;
      }
    }
    if (!ids.empty()) {
      // Payloads are exact, not only self-consistent: spot-check the newest and a random one.
      for (const int k :
           {std::stoi(ids.back().substr(8)),
            std::stoi(
                ids[static_cast<std::size_t>(rng.UniformInt(0, static_cast<int>(ids.size()) - 1))]
                    .substr(8))}) {
        auto payload = store->ReadPayload(IdOf(k));
        ASSERT_TRUE(payload) << payload.error().message;
        EXPECT_EQ(std::string(payload->begin(), payload->end()), PayloadOf(k)) << IdOf(k);
      }
    }
  }
  RecordProperty("kills", kKills);
  RecordProperty("reported_products", static_cast<int>(reported.size()));
  std::printf("[ info ] %d kills, %d of them after at least one Put; %zu products reported\n",
              kKills, kills_mid_run, reported.size());
  EXPECT_GT(kills_mid_run, kKills / 2) << "most kills should land mid-run, after some Puts";
  EXPECT_GT(reported.size(), static_cast<std::size_t>(kKills));
}

}  // namespace
}  // namespace aeroasis
