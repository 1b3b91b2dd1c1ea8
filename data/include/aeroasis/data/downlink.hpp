#pragma once
// Downlink passes and their manifests. A pass drains the store's downlink queue under a byte
// budget (ProductStore::PlanPass) and gives a DownlinkPass; its manifest is the JSON the ground
// receives with the data, listing the products in send order. The ground acknowledges a manifest
// (ProductStore::Acknowledge) with the manifest itself, possibly trimmed to what it received;
// acknowledged products are sent and never selected again.
//
// The budget rule: walk the queue in send order (value descending, then oldest first, then id);
// a product whose bytes fit in what is left of the budget is selected; one that does not fit is
// deferred and the walk goes on, so smaller, lower-value products may still fill the rest of the
// budget. A higher-value product is therefore never displaced by a lower-value one that was
// walked after it; it can only be passed over because it is too big for what is left.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/result.hpp"
#include "aeroasis/data/data_product.hpp"

namespace aeroasis {

// One selected product, as the manifest lists it.
struct ManifestItem {
  std::string id;
  ProductKind kind = ProductKind::kImage;
  std::uint64_t bytes = 0;
  double value = 0;
  MissionTime created_s = 0;
  std::uint32_t crc32 = 0;  // CRC-32 (zlib) of the payload, for the ground to check what it got
};

// A product whose payload could not be used: missing, unreadable, or not matching the checksum
// the catalog recorded.
struct PayloadProblem {
  std::string id;
  std::string file;    // the payload file's path
  std::string reason;  // what is wrong, e.g. "checksum mismatch: ..."
};

struct DownlinkPass {
  std::string store_id;   // the store the pass was drawn from (ProductStore::store_id)
  std::int64_t pass = 0;  // the store's pass number: 1, 2, ... (never reused)
  std::uint64_t budget_bytes = 0;
  std::uint64_t total_bytes = 0;       // sum of selected bytes, <= budget_bytes
  std::vector<ManifestItem> selected;  // in send order
  std::int64_t deferred_count = 0;     // unsent products not selected (did not fit)
  std::int64_t oversize_count = 0;     // of the deferred, those larger than the whole budget
  std::vector<PayloadProblem> skipped_corrupt;  // would have fit, but their payload is bad
};

// The manifest JSON: {"format", "store_id", "pass", "budget_bytes", "total_bytes",
// "selected": [{"id", "kind", "bytes", "value", "created_s", "crc32"}...], "deferred_count",
// "oversize_count", "skipped_corrupt": [{"id", "file", "reason"}...]}.
std::string ManifestToJson(const DownlinkPass& pass);

// What the ground acknowledges: a manifest as read back, possibly with `selected` trimmed to the
// products received (every other field as written; fields the manifest does not define are
// ignored, so a ground tool may add its own).
struct DownlinkAck {
  std::string source;     // where it came from, for errors (the manifest file)
  DownlinkPass manifest;  // every field the manifest carries
};

// Parses a manifest; every field is required. Errors name `source` and the field
// ("manifest.json: selected[2].crc32: ...").
Result<DownlinkAck> ParseManifest(std::string_view json_text, const std::string& source);
Result<DownlinkAck> ReadManifestFile(const std::string& path);

struct AckReport {
  std::int64_t pass = 0;
  std::int64_t marked_sent = 0;   // products this acknowledgement marked sent
  std::int64_t already_sent = 0;  // listed but already acknowledged (a repeated ack is harmless)
};

}  // namespace aeroasis
