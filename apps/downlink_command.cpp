// `aeroasis downlink`: draws the next downlink pass from a product store and writes its manifest;
// `aeroasis downlink ack` records the ground's acknowledgement of a manifest.
//   downlink --store DIR --budget BYTES --out manifest.json
//     {"format", "store_id", "pass", "budget_bytes", "total_bytes",
//      "selected": [{"id", "kind", "bytes", "value", "created_s", "crc32"}...] (send order),
//      "deferred_count", "oversize_count", "skipped_corrupt": [{"id", "file", "reason"}...]}
//   downlink ack --store DIR --manifest manifest.json
// The selection rule is in data/include/aeroasis/data/downlink.hpp. A product whose payload fails
// its checksum is skipped, named in the log and the manifest, and the pass goes on.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/data/downlink.hpp"
#include "aeroasis/data/product_store.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

struct DownlinkArgs {
  std::string store_dir;
  std::optional<std::uint64_t> budget_bytes;
  std::string out_path;
};

struct AckArgs {
  std::string store_dir;
  std::string manifest_path;
};

// Logs the error of a failed result; true when it failed.
template <class T>
bool Failed(const Result<T>& result) {
  if (!result) spdlog::error("{}", result.error().message);
  return !result;
}

Result<ProductStore> OpenExistingStore(const std::string& dir) {
  ProductStoreOptions options;
  options.create_if_missing = false;  // never invent a store to downlink from
  auto store = ProductStore::Open(dir, options);
  if (!store) return store;
  if (store->interrupted_puts_cleaned() > 0) {
    spdlog::info("{}: cleaned up after {} interrupted Put(s) (products never reported stored)", dir,
                 store->interrupted_puts_cleaned());
  }
  for (const QuarantinedFile& file : store->quarantined()) {
    spdlog::warn("{}: not in the catalog; moved to {} (kept for the operators to inspect)",
                 file.from, file.to);
  }
  return store;
}

int RunDownlink(const DownlinkArgs& args) {
  // Required here, not by CLI11: `downlink ack` has options of its own.
  if (args.store_dir.empty() || !args.budget_bytes || args.out_path.empty()) {
    spdlog::error("downlink: {} is required", args.store_dir.empty() ? "--store"
                                              : !args.budget_bytes   ? "--budget"
                                                                     : "--out");
    return 2;
  }
  auto store = OpenExistingStore(args.store_dir);
  if (Failed(store)) return 2;
  auto pass = store->PlanPass(*args.budget_bytes);
  if (Failed(pass)) return 1;
  for (const auto& bad : pass->skipped_corrupt) {
    spdlog::warn("{}: product \"{}\": {}; skipped", bad.file, bad.id, bad.reason);
  }
  const std::string text = ManifestToJson(*pass);
  if (Failed(WriteFileAtomically(args.out_path, text.data(), text.size()))) return 1;
  spdlog::info(
      "{}: pass {}: {} products, {} of {} bytes; {} deferred ({} larger than the budget), {} "
      "skipped as corrupt; manifest written to {}",
      args.store_dir, pass->pass, pass->selected.size(), pass->total_bytes, pass->budget_bytes,
      pass->deferred_count, pass->oversize_count, pass->skipped_corrupt.size(), args.out_path);
  return 0;
}

int RunAck(const AckArgs& args) {
  auto ack = ReadManifestFile(args.manifest_path);
  if (Failed(ack)) return 2;
  auto store = OpenExistingStore(args.store_dir);
  if (Failed(store)) return 2;
  auto report = store->Acknowledge(*ack);
  if (Failed(report)) return 2;
  auto unsent = store->UnsentCount();
  spdlog::info("{}: pass {} acknowledged: {} products marked sent, {} already sent; {} unsent",
               args.store_dir, report->pass, report->marked_sent, report->already_sent,
               unsent ? fmt::format("{}", *unsent) : std::string("?"));
  return 0;
}

}  // namespace

void RegisterDownlinkCommand(CLI::App& app) {
  auto args = std::make_shared<DownlinkArgs>();
  CLI::App* cmd = app.add_subcommand(
      "downlink",
      "Draw the next downlink pass from a product store under a byte budget and write its "
      "manifest (most valuable first); `downlink ack` records the ground's acknowledgement");
  cmd->add_option("--store", args->store_dir, "product store folder (e.g. OUT/store)")
      ->type_name("DIR");
  cmd->add_option("--budget", args->budget_bytes, "bytes this pass may send (a whole number >= 0)")
      ->check(WholeNumberIn(0, std::numeric_limits<std::int64_t>::max()))
      ->type_name("BYTES");
  cmd->add_option("--out", args->out_path, "manifest file to write (JSON)")->type_name("FILE");

  auto ack_args = std::make_shared<AckArgs>();
  CLI::App* ack = cmd->add_subcommand(
      "ack", "Record the ground's acknowledgement of a manifest: its products are marked sent");
  ack->add_option("--store", ack_args->store_dir, "product store folder")
      ->type_name("DIR")
      ->required();
  ack->add_option("--manifest", ack_args->manifest_path,
                  "the acknowledged manifest (as written by `downlink`, possibly trimmed to the "
                  "products received)")
      ->type_name("FILE")
      ->required();
  ack->callback([ack_args] { SetExitCode(RunAck(*ack_args)); });
  cmd->callback([args, ack] {
    if (!ack->parsed()) SetExitCode(RunDownlink(*args));
  });
}

}  // namespace aeroasis::apps
