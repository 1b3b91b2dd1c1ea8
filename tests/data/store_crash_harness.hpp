#pragma once
// The product store under SIGKILL, shared by the SIGKILL test (tests/data/crash_test.cpp) and the
// 1,000-kill stress run (bench/data_crash_stress.cpp): a forked writer stores products in a loop
// and reports, through a pipe, each product Put said was stored; it is killed at a chosen moment;
// the store is then reopened the way a restarted process would, and checked: every reported
// product is there with its exact payload, nothing is stored twice, no row lacks its payload, no
// file is left that no row lists, the catalog passes PRAGMA integrity_check. The writer also
// re-prioritizes, draws passes and acknowledges them, so kills land inside every kind of write.
//
// A SIGKILL loses nothing the kernel already has, so this checks the order of operations and
// SQLite's transactions; the fsyncs (what a power cut needs) are not exercised.
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "aeroasis/data/product_store.hpp"

namespace aeroasis::testing::crash {

inline std::string IdOf(int k) {
  char id[32];
  std::snprintf(id, sizeof id, "product-%06d", k);
  return id;
}

inline int KOf(const std::string& id) { return std::stoi(id.substr(8)); }

// Product k's payload (1 byte to `max_bytes`): its size and content follow from k alone, so the
// check knows what to expect.
inline std::string PayloadOf(int k, int max_bytes) {
  Rng rng(Mix64(static_cast<std::uint64_t>(k)));
  std::string payload(static_cast<std::size_t>(rng.UniformInt(1, max_bytes)), '\0');
  for (char& c : payload) c = static_cast<char>(rng.UniformInt(0, 255));
  return payload;
}

inline void Report(int fd, int k) {
  const std::string line = std::to_string(k) + "\n";
  if (::write(fd, line.data(), line.size()) != static_cast<ssize_t>(line.size())) ::_exit(5);
}

// The writer: runs until killed. Product ids go up from `first_k`; a Put refused because the id
// is already there (a previous writer stored it and was killed before reporting) counts as stored.
[[noreturn]] inline void Writer(const std::string& dir, int fd, int first_k, std::uint64_t seed,
                                int max_payload_bytes) {
  auto store = ProductStore::Open(dir);
  if (!store) ::_exit(3);
  Rng rng(seed);
  for (int k = first_k;; ++k) {
    DataProduct p;
    p.id = IdOf(k);
    p.value = rng.Uniform(0, 10);
    p.created_s = k;
    p.provenance = "crash harness";
    const std::string payload = PayloadOf(k, max_payload_bytes);
    if (!store->Put(p, payload) && !store->Get(p.id)) ::_exit(4);
    Report(fd, k);
    if (k % 3 == 0 && k > 0) (void)store->SetValue(IdOf(k - 1), rng.Uniform(0, 10));
    if (k % 5 == 0) {
      auto pass = store->PlanPass(64 * 1024);
      if (pass && !pass->selected.empty()) {
        DownlinkAck ack{"crash harness", *pass};
        ack.manifest.selected.resize(1);  // the ground received the first product
        (void)store->Acknowledge(ack);
      }
    }
  }
}

// Reads what the pipe has until `deadline`, or to EOF; with `until_first_report`, only until a
// whole report has come.
inline void ReadReportsUntil(int fd, std::chrono::steady_clock::time_point deadline,
                             std::string* text, bool until_first_report = false) {
  char buffer[4096];
  for (;;) {
    if (until_first_report && text->find('\n') != std::string::npos) return;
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

inline void DrainReports(int fd, std::string* text) {
  char buffer[4096];
  for (ssize_t n; (n = ::read(fd, buffer, sizeof buffer)) > 0;) {
    text->append(buffer, static_cast<std::size_t>(n));
  }
}

struct Kill {
  std::vector<int> reported;  // what the writer reported stored before it died, in order
  bool by_sigkill = false;    // false: it stopped by itself (exit_status says why)
  int exit_status = 0;
  std::string error;  // a harness failure (fork, pipe, kill)
};

// When the kill's delay starts: at the fork (it may land while the store opens), or at the
// writer's first report, so that a loaded machine, slow to open the store, still kills it mid-run.
enum class KillFrom { kFork, kFirstReport };

// Forks a writer on `dir` starting at product `first_k`, kills it with SIGKILL `delay_ms` after
// `from`, and returns what it reported.
inline Kill RunWriterAndKill(const std::string& dir, int first_k, std::uint64_t seed,
                             double delay_ms, int max_payload_bytes,
                             KillFrom from = KillFrom::kFork) {
  Kill out;
  int fds[2];
  if (::pipe(fds) != 0) return {{}, false, 0, "pipe failed"};
  const pid_t pid = ::fork();
  if (pid < 0) return {{}, false, 0, "fork failed"};
  if (pid == 0) {
    ::close(fds[0]);
    Writer(dir, fds[1], first_k, seed, max_payload_bytes);
  }
  ::close(fds[1]);
  std::string text;
  if (from == KillFrom::kFirstReport) {
    // Bounded: a writer that never reports is killed all the same, and the test sees no Put.
    ReadReportsUntil(fds[0], std::chrono::steady_clock::now() + std::chrono::seconds(60), &text,
                     /*until_first_report=*/true);
  }
  ReadReportsUntil(fds[0],
                   std::chrono::steady_clock::now() +
                       std::chrono::microseconds(static_cast<std::int64_t>(delay_ms * 1000)),
                   &text);
  if (::kill(pid, SIGKILL) != 0) out.error = "kill failed";
  int status = 0;
  ::waitpid(pid, &status, 0);
  out.by_sigkill = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  out.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  DrainReports(fds[0], &text);  // what it wrote before it died
  ::close(fds[0]);
  std::size_t start = 0;
  for (std::size_t end; (end = text.find('\n', start)) != std::string::npos; start = end + 1) {
    out.reported.push_back(std::stoi(text.substr(start, end - start)));
  }
  return out;
}

// What a restart found. Every vector empty and open_error empty: nothing lost, nothing twice.
struct RestartFindings {
  std::string open_error;                // Open or Check failed
  std::string integrity = "ok";          // PRAGMA integrity_check
  std::vector<std::string> lost;         // reported stored, not in the store
  std::vector<std::string> duplicated;   // in the catalog more than once
  std::vector<std::string> bad_payload;  // missing, failing its checksum, or not the bytes written
  std::vector<std::string> unexpected;   // in the store, never reported, not the one in flight
  std::vector<std::string> orphans;      // payload files no row lists, after Open
  std::vector<std::string> quarantined;  // files Open took for somebody else's
  std::int64_t interrupted_puts_cleaned = 0;
  std::int64_t products = 0;
  bool ok() const {
    return open_error.empty() && integrity == "ok" && lost.empty() && duplicated.empty() &&
           bad_payload.empty() && unexpected.empty() && orphans.empty() && quarantined.empty();
  }
};

// Reopens the store in `dir` and checks it against `reported` (every product reported stored so
// far); `in_flight_k` is the one product that may be there unreported (the writer died after its
// Put committed and before it reported). Compares every payload with what was written.
inline RestartFindings CheckAfterRestart(const std::string& dir, const std::set<int>& reported,
                                         int in_flight_k, int max_payload_bytes) {
  RestartFindings f;
  auto store = ProductStore::Open(dir);
  if (!store) {
    f.open_error = store.error().message;
    return f;
  }
  f.interrupted_puts_cleaned = store->interrupted_puts_cleaned();
  for (const auto& q : store->quarantined()) f.quarantined.push_back(q.from);
  auto check = store->Check();
  if (!check) {
    f.open_error = check.error().message;
    return f;
  }
  f.integrity = check->integrity;
  for (const auto& bad : check->bad_payloads) f.bad_payload.push_back(bad.id + ": " + bad.reason);
  f.orphans = check->orphan_files;
  for (const auto& file : check->quarantined_files) f.quarantined.push_back(file);
  auto ids = store->Ids();
  if (!ids) {
    f.open_error = ids.error().message;
    return f;
  }
  f.products = static_cast<std::int64_t>(ids->size());
  std::set<std::string> stored;
  for (const auto& id : *ids) {
    if (!stored.insert(id).second) f.duplicated.push_back(id);
    const int k = KOf(id);
    if (!reported.count(k) && k != in_flight_k) f.unexpected.push_back(id);
    auto payload = store->ReadPayload(id);
    if (payload &&
        std::string(payload->begin(), payload->end()) != PayloadOf(k, max_payload_bytes)) {
      f.bad_payload.push_back(id + ": not the bytes written");
    }
  }
  for (const int k : reported) {
    if (!stored.count(IdOf(k))) f.lost.push_back(IdOf(k));
  }
  return f;
}

}  // namespace aeroasis::testing::crash
