#pragma once
// The persistent data-product store and its downlink queue.
//
// A store is a folder:
//   DIR/catalog.sqlite   the catalog (SQLite, WAL, synchronous=FULL): products, values, passes,
//                        acks, and the payload names of Puts in progress
//   DIR/payloads/        one file per product, written atomically, its CRC-32 in the catalog
//   DIR/quarantine/      payload-folder files the catalog does not list, moved aside by Open
//   DIR/store.lock       held (flock) by every open store; see Open
//
// Durability (Put): the payload's file name is first recorded in the catalog as pending (its own
// transaction); the payload is written to a temporary file, fsynced, renamed to its final name
// and the folder fsynced; only then is the catalog row inserted and the pending name dropped, in
// one transaction (synchronous=FULL: durable at COMMIT); only then does Put return Ok. So a
// process killed at any moment, or a power cut, never leaves a catalog row without its payload,
// and every product Put reported stored is there after a restart. A kill between the rename and
// the COMMIT leaves a payload file no row refers to, but its name is pending: provably the store's
// own leftover, which Open removes when it is the only user of the store. Any other file in the
// payload folder that no row lists is never removed: Open moves it to DIR/quarantine/ and names
// it (quarantined()). Product ids are unique (a catalog constraint), so nothing is stored twice.
//
// One ProductStore object is not thread-safe; several processes may open one store (SQLite
// serializes the writes; a writer waits up to busy_timeout_ms for another).
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/data/data_product.hpp"
#include "aeroasis/data/downlink.hpp"

namespace aeroasis {

struct ProductStoreOptions {
  // Make an empty store when DIR does not exist or is an empty folder (never anywhere else: a
  // folder with an empty or unreadable catalog is an error, not a new store). When false, a
  // missing store is an error (the downlink command, which must not invent a store).
  bool create_if_missing = true;
  // fsync each payload file and the payloads folder before its catalog row commits. Turning it
  // off keeps the order of operations, so a killed process still loses nothing reported stored,
  // but a power cut may then lose payloads whose rows committed: for building large fixtures
  // (benchmarks, tests) only, never on the vehicle.
  bool sync_payloads = true;
  // How long a write waits for another process holding the catalog's write lock.
  int busy_timeout_ms = 5000;
  // A downlink pass reads back each product it would select and checks its CRC-32; a bad one is
  // skipped and reported (DownlinkPass::skipped_corrupt) and the pass goes on.
  bool verify_payloads_in_pass = true;
  // The payload bytes the store may hold (bytes, >= 1; none: no limit but the disk's), sent
  // products included: the store never deletes. A Put that would go past it is refused (see
  // Put). ProductStore::SetCapacityBytes changes it while open.
  std::optional<std::uint64_t> capacity_bytes;

  static const ParameterTable<ProductStoreOptions>& Parameters();
  Status Validate(std::string_view source = "store") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// One product as the catalog holds it.
struct StoredProduct {
  DataProduct product;
  std::string payload_file;       // the payload file's path
  std::uint32_t crc32 = 0;        // CRC-32 (zlib) of the payload
  std::int64_t sent_in_pass = 0;  // the pass whose acknowledgement marked it sent; 0: unsent
};

// One product to Put in a batch.
struct ProductToPut {
  DataProduct product;
  std::span<const std::uint8_t> payload;
};

// A re-prioritization: `id`'s science value becomes `value` (>= 0).
struct ValueUpdate {
  std::string id;
  double value = 0;
};

// A payload-folder file no catalog row lists, moved aside by Open (never overwriting a file).
struct QuarantinedFile {
  std::string from;  // where it was, DIR/payloads/NAME
  std::string to;    // where it is now, DIR/quarantine/NAME (a ".N" suffix if NAME was taken)
};

// The result of ProductStore::Check.
struct StoreCheckReport {
  std::string integrity = "ok";  // PRAGMA integrity_check: "ok" or what SQLite found
  std::int64_t products = 0;
  std::vector<PayloadProblem> bad_payloads;    // missing, unreadable or failing the checksum
  std::vector<std::string> orphan_files;       // payload folder files no catalog row refers to
  std::vector<std::string> quarantined_files;  // files in DIR/quarantine/
  bool ok() const { return integrity == "ok" && bad_payloads.empty(); }
};

class ProductStore {
 public:
  // Opens the store in `dir`, making it (atomically: the catalog is built under a temporary name
  // and renamed) when `dir` is missing or empty and options.create_if_missing. Errors name the
  // path: a `dir` that is a file, a folder with other things in it and no catalog, a catalog that
  // is empty, unreadable, not an SQLite database or not a product store's (meta.format,
  // meta.version, its tables). When no other process has the store open, removes what killed
  // Puts left (interrupted_puts_cleaned()) and quarantines every other unlisted payload-folder
  // file (quarantined()).
  static Result<ProductStore> Open(const std::string& dir, const ProductStoreOptions& options = {});

  ProductStore(ProductStore&& other) noexcept;
  ProductStore& operator=(ProductStore&& other) noexcept;
  ~ProductStore();

  const std::string& dir() const;
  // A random id made with the store; manifests carry it so an ack for another store is refused.
  const std::string& store_id() const;
  // Puts that Open found interrupted (a pending payload name with no product row); their
  // leftover files were removed.
  std::int64_t interrupted_puts_cleaned() const;
  // Payload-folder files no catalog row lists that Open moved to DIR/quarantine/.
  const std::vector<QuarantinedFile>& quarantined() const;

  // Stores one product; its payload's size is product.bytes (0 means "take it from the payload";
  // any other mismatch is an error). Returns Ok only once product and payload are durable. An id
  // already in the store is an error and changes nothing; so is a product that does not fit in
  // the capacity (its message says "store full" and names the product, the bytes held and the
  // capacity): a full store refuses what is new and keeps everything it holds. Errors name the
  // product id.
  Status Put(const DataProduct& product, std::span<const std::uint8_t> payload);
  Status Put(const DataProduct& product, std::string_view payload);
  // Stores several products in one catalog transaction (all or none); the payloads are written
  // first, then the folder synced once. Much faster than one Put each when payloads are small.
  Status PutBatch(std::span<const ProductToPut> products);

  // The catalog entry of `id`; an unknown id is an error.
  Result<StoredProduct> Get(std::string_view id) const;
  // The payload of `id`, checked against the catalog's size and CRC-32; an error names the
  // product and the payload file.
  Result<std::vector<std::uint8_t>> ReadPayload(std::string_view id) const;
  // Every product id, in the order they were stored.
  Result<std::vector<std::string>> Ids() const;
  Result<std::int64_t> Count() const;
  // The payload bytes of every product held, sent or not: what counts against the capacity.
  Result<std::uint64_t> StoredBytes() const;
  std::optional<std::uint64_t> capacity_bytes() const;
  // Whether `bytes` more would fit in the capacity now: false is what a Put of them is refused
  // for as "store full".
  Result<bool> Fits(std::uint64_t bytes) const;
  // A new capacity from now (none: no limit): a failed memory bank, an operator's limit, or a
  // test filling the store. Below what is held already, nothing is removed: the store is full and
  // refuses every new product. 0 is an error.
  Status SetCapacityBytes(std::optional<std::uint64_t> capacity_bytes);
  Result<std::int64_t> UnsentCount() const;

  // Re-prioritization: new information (analysis, redundancy with what is queued) changes a
  // product's value and so its place in the queue. SetValues is one transaction: an unknown id or
  // a bad value rejects the whole update. Changing a sent product's value is allowed and has no
  // effect on the queue.
  Status SetValue(std::string_view id, double value);
  Status SetValues(std::span<const ValueUpdate> updates);

  // The downlink queue: unsent products in send order (value descending, then oldest created_s
  // first, then id). `limit` < 0: all.
  Result<std::vector<StoredProduct>> Queue(std::int64_t limit = -1) const;

  // One downlink pass under `budget_bytes` (the rule is in downlink.hpp). The pass is recorded
  // in the catalog so its acknowledgement can be checked; it does not change the queue: until
  // the ground acknowledges, the next pass selects the same products again (a lost downlink is
  // resent).
  Result<DownlinkPass> PlanPass(std::uint64_t budget_bytes);

  // Records the ground's acknowledgement: every listed product is marked sent in its pass and
  // never selected again. Every field of the manifest is checked against what the store holds and
  // what the pass recorded (store_id, pass, budget_bytes, total_bytes, deferred_count,
  // oversize_count, skipped_corrupt; each product's id, kind, bytes, value, created_s, crc32); a
  // mismatch refuses the whole ack, naming ack.source, the product and the field.
  Result<AckReport> Acknowledge(const DownlinkAck& ack);

  // A full check: PRAGMA integrity_check, every payload against its size and CRC-32, and payload
  // files no row refers to. Reads every payload: for tests and ground tools, not the flight loop.
  Result<StoreCheckReport> Check() const;

 private:
  struct Impl;
  explicit ProductStore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace aeroasis
