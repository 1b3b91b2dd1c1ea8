#include "aeroasis/data/product_store.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <system_error>
#include <unordered_set>
#include <utility>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/random.hpp"
#include "payload_file.hpp"
#include "sqlite_db.hpp"

namespace aeroasis {

namespace fs = std::filesystem;
using data_internal::Database;
using data_internal::Statement;
using data_internal::Transaction;

namespace {

constexpr const char* kFormat = "aeroasis-product-store";
// Version 2 records what each pass sent in full (its counts, skipped products, each item's
// value), so an acknowledgement is checked field by field, and the pending payload names.
constexpr int kSchemaVersion = 2;
constexpr const char* kCatalogName = "catalog.sqlite";
// The catalog is built under this name and renamed, so a catalog.sqlite always holds a schema.
constexpr const char* kNewCatalogName = "catalog.sqlite.new";
constexpr const char* kPayloadDirName = "payloads";
constexpr const char* kQuarantineDirName = "quarantine";
constexpr const char* kLockName = "store.lock";
constexpr const char* kTempSuffix = ".tmp";  // WriteFileAtomically's temporary name
constexpr std::size_t kMaxIdBytes = 256;
constexpr std::size_t kMaxNameIdChars = 64;  // of the id, in a payload file name

// sent_pass = 0 is "unsent"; the partial index is the downlink queue in send order, and covers
// what a pass walks (bytes; seq is the rowid).
constexpr const char* kSchema = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL) WITHOUT ROWID;
CREATE TABLE products(
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL,
  bytes INTEGER NOT NULL CHECK (bytes >= 0),
  value REAL NOT NULL CHECK (value >= 0),
  created_s REAL NOT NULL,
  lat_deg REAL,
  lon_deg REAL,
  alt_m REAL,
  provenance TEXT NOT NULL,
  payload_file TEXT NOT NULL UNIQUE,
  crc32 INTEGER NOT NULL,
  sent_pass INTEGER NOT NULL DEFAULT 0);
CREATE INDEX products_queue ON products(value DESC, created_s, id, bytes) WHERE sent_pass = 0;
CREATE TABLE passes(
  pass INTEGER PRIMARY KEY AUTOINCREMENT,
  budget_bytes INTEGER NOT NULL,
  total_bytes INTEGER NOT NULL,
  selected INTEGER NOT NULL,
  deferred INTEGER NOT NULL,
  oversize INTEGER NOT NULL,
  skipped TEXT NOT NULL);
CREATE TABLE pass_items(
  pass INTEGER NOT NULL,
  seq INTEGER NOT NULL,
  position INTEGER NOT NULL,
  value REAL NOT NULL,
  PRIMARY KEY (pass, seq)) WITHOUT ROWID;
CREATE TABLE pending_payloads(name TEXT PRIMARY KEY) WITHOUT ROWID;
)sql";

// The tables of kSchema, for checking an existing catalog.
constexpr const char* kTables[] = {"meta", "products", "passes", "pass_items", "pending_payloads"};

// The skipped_corrupt list of a pass as the passes table records it: a JSON array of
// [id, file, reason], compared as text with the acknowledged manifest's.
std::string SkippedRecord(const std::vector<PayloadProblem>& skipped) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& bad : skipped) out.push_back({bad.id, bad.file, bad.reason});
  return JsonText(out);
}

constexpr const char* kProductColumns =
    "id, kind, bytes, value, created_s, lat_deg, lon_deg, alt_m, provenance, payload_file, crc32, "
    "sent_pass";

template <class T>
tl::unexpected<Error> Forward(const Result<T>& r) {
  return tl::unexpected(r.error());
}

// flock(2) on DIR/store.lock: every open store holds it shared; Open holds it exclusively while
// it removes orphans, which is safe only when nobody else can be writing.
class LockFile {
 public:
  LockFile() = default;
  explicit LockFile(int fd) : fd_(fd) {}
  LockFile(LockFile&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  LockFile& operator=(LockFile&& other) noexcept {
    if (this != &other) {
      if (fd_ >= 0) ::close(fd_);
      fd_ = std::exchange(other.fd_, -1);
    }
    return *this;
  }
  ~LockFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

std::string RandomHex(int bytes) {
  std::random_device device;
  std::string hex;
  for (int i = 0; i < bytes; i += 4) hex += fmt::format("{:08x}", device());
  return hex.substr(0, static_cast<std::size_t>(bytes) * 2);
}

// The id's file-name-safe characters, then a unique suffix: names never collide, so a payload
// file is only ever written once, and a half-finished Put never touches another product's file.
std::string PayloadFileName(std::string_view id, std::uint64_t unique) {
  std::string name;
  for (char c : id) {
    if (name.size() == kMaxNameIdChars) break;
    const bool safe = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '-' || c == '_' || (c == '.' && !name.empty());
    name += safe ? c : '_';
  }
  return fmt::format("{}-{:016x}.bin", name, unique);
}

Status ValidateProduct(const DataProduct& p, std::size_t payload_size) {
  bool printable = !p.id.empty() && p.id.size() <= kMaxIdBytes;
  for (unsigned char c : p.id) printable = printable && c >= 0x20 && c < 0x7f;
  if (!printable) {
    return Fail(fmt::format("product \"{}\": id: expected 1 to {} printable ASCII characters", p.id,
                            kMaxIdBytes));
  }
  if (!std::isfinite(p.value) || p.value < 0) {
    return Fail(
        fmt::format("product \"{}\": value: expected a finite number >= 0, got {}", p.id, p.value));
  }
  if (!std::isfinite(p.created_s)) {
    return Fail(fmt::format("product \"{}\": created_s: expected a finite mission time, got {}",
                            p.id, p.created_s));
  }
  if (p.location && (!IsValidLatLon(p.location->lat_deg, p.location->lon_deg) ||
                     !std::isfinite(p.location->alt_m))) {
    return Fail(
        fmt::format("product \"{}\": location: expected a valid latitude, longitude and "
                    "altitude, got ({}, {}, {})",
                    p.id, p.location->lat_deg, p.location->lon_deg, p.location->alt_m));
  }
  if (p.bytes != 0 && p.bytes != payload_size) {
    return Fail(fmt::format("product \"{}\": bytes: expected the payload size ({}), got {}", p.id,
                            payload_size, p.bytes));
  }
  if (payload_size > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    return Fail(fmt::format("product \"{}\": payload too large", p.id));
  }
  if (std::string_view(ProductKindName(p.kind)) == "unknown") {
    return Fail(fmt::format("product \"{}\": kind: not a ProductKind ({})", p.id,
                            static_cast<int>(p.kind)));
  }
  return Ok();
}

}  // namespace

const ParameterTable<ProductStoreOptions>& ProductStoreOptions::Parameters() {
  static const ParameterTable<ProductStoreOptions> table({
      {"create_if_missing",
       &ProductStoreOptions::create_if_missing,
       {},
       "",
       "make an empty store in a missing or empty folder (never anywhere else)"},
      {"sync_payloads",
       &ProductStoreOptions::sync_payloads,
       {},
       "",
       "fsync each payload and its folder before its catalog row commits (off: fixtures only)"},
      {"busy_timeout_ms", &ProductStoreOptions::busy_timeout_ms, ParameterRange::AtLeast(0), "ms",
       "how long a write waits for another process's catalog lock"},
      {"verify_payloads_in_pass",
       &ProductStoreOptions::verify_payloads_in_pass,
       {},
       "",
       "a downlink pass checks each selected payload's CRC-32 and skips a bad one"},
      {"capacity_bytes", &ProductStoreOptions::capacity_bytes, ParameterRange::AtLeast(1), "bytes",
       "payload bytes the store may hold, sent products included; none: the disk's limit"},
  });
  return table;
}

Status ProductStoreOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

struct ProductStore::Impl {
  Impl(std::string dir_in, ProductStoreOptions options_in, LockFile lock_in, Database db_in)
      : dir(std::move(dir_in)),
        payload_dir(fs::path(dir) / kPayloadDirName),
        options(options_in),
        name_salt(std::random_device{}() ^ (std::uint64_t{std::random_device{}()} << 32) ^
                  static_cast<std::uint64_t>(::getpid())),
        lock(std::move(lock_in)),
        db(std::move(db_in)) {
    payload_prefix = payload_dir.string() + "/";
  }

  std::string dir;
  fs::path payload_dir;
  ProductStoreOptions options;
  std::string store_id;
  std::int64_t interrupted_puts_cleaned = 0;
  std::vector<QuarantinedFile> quarantined;
  std::uint64_t name_salt;
  std::uint64_t name_counter = 0;
  std::string payload_prefix;         // payload_dir and a '/', for building payload paths fast
  std::vector<std::uint8_t> scratch;  // payload read buffer, reused
  int payload_fd = -1;                // payload_dir, open: payloads are read relative to it
  LockFile lock;  // released after the database closes (members go in reverse order)
  Database db;
  // Prepared statements: declared after db, so finalized before it closes.
  Statement find_seq;      // id -> seq, sent_pass
  Statement find_acked;    // id -> seq, sent_pass, kind, bytes, created_s, crc32
  Statement add_pending;   // a payload name, before its file is written
  Statement drop_pending;  // a payload name, with its row
  Statement insert;        // a product row
  Statement get_by_id;     // id -> full row
  Statement get_by_seq;    // seq -> full row
  Statement set_value;     // value, id
  Statement queue_walk;    // unsent (seq, bytes) in send order
  Statement queue_full;    // unsent full rows in send order, LIMIT ?
  Statement insert_pass;   // budget, total, selected
  Statement insert_item;   // pass, seq, position
  Statement find_pass;     // pass -> budget_bytes, total_bytes, deferred, oversize, skipped
  Statement find_item;     // pass, seq -> value
  Statement mark_sent;     // pass, seq

  ~Impl() {
    if (payload_fd >= 0) ::close(payload_fd);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  const std::string& catalog() const { return db.path(); }

  // What is wrong with a product's payload file, or nothing; its bytes are left in `scratch`.
  std::optional<std::string> PayloadFault(const StoredProduct& stored) {
    const std::string name = stored.payload_file.substr(payload_prefix.size());
    if (const int error =
            data_internal::ReadFileAt(payload_fd, name, stored.product.bytes, &scratch)) {
      if (error == ENOENT) return "payload file missing";
      return fmt::format("cannot read the payload: {}", std::strerror(error));
    }
    if (scratch.size() != stored.product.bytes) {
      return fmt::format("payload is {} bytes, the catalog says {}", scratch.size(),
                         stored.product.bytes);
    }
    const std::uint32_t crc = data_internal::Crc32(scratch);
    if (crc != stored.crc32) {
      return fmt::format(
          "checksum mismatch: the payload's CRC-32 is {:08x}, the catalog says {:08x}", crc,
          stored.crc32);
    }
    return std::nullopt;
  }

  Status Prepare() {
    struct {
      Statement* stmt;
      std::string sql;
    } const statements[] = {
        {&find_seq, "SELECT seq, sent_pass FROM products WHERE id = ?1"},
        {&find_acked,
         "SELECT seq, sent_pass, kind, bytes, created_s, crc32 FROM products WHERE id = ?1"},
        {&add_pending, "INSERT INTO pending_payloads(name) VALUES (?1)"},
        {&drop_pending, "DELETE FROM pending_payloads WHERE name = ?1"},
        {&insert,
         "INSERT INTO products(id, kind, bytes, value, created_s, lat_deg, lon_deg, alt_m, "
         "provenance, payload_file, crc32) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)"},
        {&get_by_id, fmt::format("SELECT {} FROM products WHERE id = ?1", kProductColumns)},
        {&get_by_seq, fmt::format("SELECT {} FROM products WHERE seq = ?1", kProductColumns)},
        {&set_value, "UPDATE products SET value = ?1 WHERE id = ?2"},
        {&queue_walk,
         "SELECT seq, bytes FROM products INDEXED BY products_queue WHERE sent_pass = 0 "
         "ORDER BY value DESC, created_s, id"},
        {&queue_full, fmt::format("SELECT {} FROM products INDEXED BY products_queue WHERE "
                                  "sent_pass = 0 ORDER BY value DESC, created_s, id LIMIT ?1",
                                  kProductColumns)},
        {&insert_pass,
         "INSERT INTO passes(budget_bytes, total_bytes, selected, deferred, oversize, skipped) "
         "VALUES (?1, ?2, ?3, ?4, ?5, ?6)"},
        {&insert_item,
         "INSERT INTO pass_items(pass, seq, position, value) VALUES (?1, ?2, ?3, ?4)"},
        {&find_pass,
         "SELECT budget_bytes, total_bytes, deferred, oversize, skipped FROM passes "
         "WHERE pass = ?1"},
        {&find_item, "SELECT value FROM pass_items WHERE pass = ?1 AND seq = ?2"},
        {&mark_sent, "UPDATE products SET sent_pass = ?1 WHERE seq = ?2"},
    };
    for (const auto& s : statements) {
      auto stmt = db.Prepare(s.sql);
      if (!stmt) return Forward(stmt);
      *s.stmt = std::move(*stmt);
    }
    return Ok();
  }

  // Reads the row `stmt` is on (kProductColumns).
  Result<StoredProduct> RowToProduct(const Statement& stmt) const {
    StoredProduct s;
    DataProduct& p = s.product;
    p.id = stmt.Text(0);
    const std::string kind_name = stmt.Text(1);
    auto kind = ParseProductKind(kind_name, std::string());
    if (!kind) {  // the source is worth building only for the error
      return Forward(
          ParseProductKind(kind_name, fmt::format("{}: products.kind of \"{}\"", catalog(), p.id)));
    }
    p.kind = *kind;
    p.bytes = static_cast<std::uint64_t>(stmt.Int(2));
    p.value = stmt.Real(3);
    p.created_s = stmt.Real(4);
    if (!stmt.IsNull(5)) p.location = GeoPoint{stmt.Real(5), stmt.Real(6), stmt.Real(7)};
    p.provenance = stmt.Text(8);
    s.payload_file = payload_prefix;
    s.payload_file += stmt.Text(9);
    s.crc32 = static_cast<std::uint32_t>(stmt.Int(10));
    s.sent_in_pass = stmt.Int(11);
    return s;
  }

  // Runs a one-row lookup by a bound key; an absent row is the error `missing()` says.
  template <class MissingMessage>
  Result<StoredProduct> LookUp(Statement& stmt, const MissingMessage& missing) {
    auto row = stmt.Step();
    Result<StoredProduct> out =
        row ? (*row ? RowToProduct(stmt) : Fail(missing())) : Result<StoredProduct>(Forward(row));
    stmt.Reset();
    return out;
  }

  Result<std::uint64_t> StoredBytes() {
    auto text = db.QueryText("SELECT coalesce(sum(bytes), 0) FROM products");
    if (!text) return Forward(text);
    return std::stoull(*text);
  }

  Result<bool> Fits(std::uint64_t bytes) {
    if (!options.capacity_bytes) return true;
    auto held = StoredBytes();
    if (!held) return Forward(held);
    return *held + bytes <= *options.capacity_bytes;
  }

  Result<std::int64_t> CountWhere(const char* where) {
    auto text = db.QueryText(fmt::format("SELECT count(*) FROM products{}", where));
    if (!text) return Forward(text);
    return std::stoll(*text);
  }

  // Payload folder files no catalog row names: what a Put killed between its rename and its
  // commit leaves (its name pending), a Put in progress in another process, or something else.
  Result<std::vector<fs::path>> Orphans() {
    auto names = db.QueryColumn("SELECT payload_file FROM products");
    if (!names) return Forward(names);
    const std::unordered_set<std::string> known(names->begin(), names->end());
    std::vector<fs::path> orphans;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(payload_dir, ec)) {
      if (!known.count(entry.path().filename().string())) orphans.push_back(entry.path());
    }
    if (ec) return Fail(fmt::format("{}: cannot list: {}", payload_dir.string(), ec.message()));
    std::sort(orphans.begin(), orphans.end());
    return orphans;
  }

  // Only called while holding the lock exclusively: nobody else can be between a pending name
  // and its commit. A pending name with no row is a Put that was killed: its files (the payload,
  // its temporary) are the store's own and are removed; then every other unlisted file is moved
  // to the quarantine folder, never removed.
  Status RecoverInterruptedPuts() {
    auto pending = db.QueryColumn(
        "SELECT name FROM pending_payloads WHERE name NOT IN (SELECT payload_file FROM products)");
    if (!pending) return Forward(pending);
    for (const auto& name : *pending) {
      for (const std::string& file : {name, name + kTempSuffix}) {
        if (::unlinkat(payload_fd, file.c_str(), 0) != 0 && errno != ENOENT) {
          return Fail(fmt::format("{}: cannot remove the leftover of an interrupted Put: {}",
                                  (payload_dir / file).string(), std::strerror(errno)));
        }
      }
    }
    interrupted_puts_cleaned = static_cast<std::int64_t>(pending->size());
    if (!pending->empty() && options.sync_payloads) {
      if (auto s = SyncDirectory(payload_dir); !s) return s;
    }
    // Only once the files are gone: a kill before this leaves the names for the next Open.
    if (auto s = db.Exec("DELETE FROM pending_payloads"); !s) return s;

    auto orphans = Orphans();
    if (!orphans) return Forward(orphans);
    if (orphans->empty()) return Ok();
    const fs::path quarantine_dir = fs::path(dir) / kQuarantineDirName;
    std::error_code ec;
    const bool made = fs::create_directory(quarantine_dir, ec);
    if (ec) {
      return Fail(fmt::format("{}: cannot make the quarantine folder: {}", quarantine_dir.string(),
                              ec.message()));
    }
    if (made) {
      if (auto s = SyncDirectory(dir); !s) return s;
    }
    for (const auto& from : *orphans) {
      auto to = data_internal::MoveWithoutReplacing(from, quarantine_dir);
      if (!to) return Forward(to);
      quarantined.push_back({from.string(), to->string()});
    }
    if (auto s = SyncDirectory(quarantine_dir); !s) return s;
    return SyncDirectory(payload_dir);
  }
};

namespace {

// Builds a new catalog under a temporary name (rollback journal, so nothing but the one file
// remains once it is closed), then renames it into place: a catalog.sqlite is never without its
// schema, and a creation killed half-way leaves only the temporary, which the next creation
// replaces. Called holding the store lock exclusively.
Status CreateCatalog(const fs::path& root, int busy_timeout_ms) {
  const fs::path temp = root / kNewCatalogName;
  std::error_code ec;
  for (const fs::path& stale : {temp, fs::path(temp).concat("-journal")}) {
    fs::remove(stale, ec);
    if (ec) return Fail(fmt::format("{}: cannot remove: {}", stale.string(), ec.message()));
  }
  {
    auto db = Database::Open(temp.string(), /*create=*/true, busy_timeout_ms);
    if (!db) return Forward(db);
    if (auto s = db->Exec("PRAGMA synchronous = FULL"); !s) return s;
    Transaction tx(*db);
    if (auto s = tx.Begin(); !s) return s;
    if (auto s = db->Exec(kSchema); !s) return s;
    auto meta = db->Prepare("INSERT INTO meta(key, value) VALUES (?1, ?2)");
    if (!meta) return Forward(meta);
    const std::pair<const char*, std::string> rows[] = {
        {"format", kFormat},
        {"version", std::to_string(kSchemaVersion)},
        {"store_id", RandomHex(16)},
    };
    for (const auto& [key, value] : rows) {
      meta->Reset();
      meta->Bind(1, std::string_view(key)).Bind(2, std::string_view(value));
      if (auto s = meta->Run(); !s) return s;
    }
    if (auto s = tx.Commit(); !s) return s;  // synchronous=FULL: the file is synced
  }
  const fs::path catalog = root / kCatalogName;
  if (::rename(temp.c_str(), catalog.c_str()) != 0) {
    return Fail(fmt::format("{}: cannot rename {} to it: {}", catalog.string(), temp.string(),
                            std::strerror(errno)));
  }
  return SyncDirectory(root);
}

// Checks that an existing catalog is a product store's: its format, version and tables.
Status CheckCatalog(Database& db, std::string* store_id) {
  auto tables = db.QueryColumn("SELECT name FROM sqlite_schema WHERE type = 'table'");
  if (!tables) return Forward(tables);
  if (tables->empty()) {
    return Fail(fmt::format(
        "{}: not a product store catalog: it has no tables (refused rather than made into a new "
        "store; nothing in the folder was changed)",
        db.path()));
  }
  const std::unordered_set<std::string> present(tables->begin(), tables->end());
  if (!present.count("meta")) {
    return Fail(
        fmt::format("{}: not a product store catalog: it has tables but no meta table", db.path()));
  }
  auto format = db.QueryText("SELECT value FROM meta WHERE key = 'format'");
  if (!format) return Forward(format);
  if (*format != kFormat) {
    return Fail(
        fmt::format("{}: meta.format: expected \"{}\", got \"{}\"", db.path(), kFormat, *format));
  }
  auto version = db.QueryText("SELECT value FROM meta WHERE key = 'version'");
  if (!version) return Forward(version);
  if (*version != std::to_string(kSchemaVersion)) {
    return Fail(fmt::format("{}: meta.version: expected {}, got \"{}\"", db.path(), kSchemaVersion,
                            *version));
  }
  for (const char* table : kTables) {
    if (!present.count(table)) {
      return Fail(fmt::format("{}: not a product store catalog: no table {}", db.path(), table));
    }
  }
  auto id = db.QueryText("SELECT value FROM meta WHERE key = 'store_id'");
  if (!id) return Forward(id);
  if (id->empty()) return Fail(fmt::format("{}: meta.store_id: missing", db.path()));
  *store_id = *id;
  return Ok();
}

// The names a folder being made into a store may already hold: the lock, and what a first Open
// killed while building the catalog leaves.
bool IsNewStoreEntry(const std::string& name) {
  return name == kLockName || name == kNewCatalogName ||
         name == std::string(kNewCatalogName) + "-journal";
}

// Takes the lock exclusively, waiting up to `timeout_ms` for other users to let it go.
bool LockExclusively(int fd, int timeout_ms) {
  for (int waited_ms = 0;; waited_ms += 10) {
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return true;
    if (errno != EWOULDBLOCK || waited_ms >= timeout_ms) return false;
    ::usleep(10 * 1000);
  }
}

}  // namespace

Result<ProductStore> ProductStore::Open(const std::string& dir,
                                        const ProductStoreOptions& options) {
  if (auto s = options.Validate(); !s) return Forward(s);
  const fs::path root(dir);
  std::error_code ec;
  const fs::file_status status = fs::status(root, ec);
  if (status.type() == fs::file_type::not_found) {
    if (!options.create_if_missing) {
      return Fail(fmt::format("{}: no product store there (the folder does not exist)", dir));
    }
    fs::create_directories(root, ec);
    if (ec) return Fail(fmt::format("{}: cannot make the store folder: {}", dir, ec.message()));
    if (options.sync_payloads) {
      if (auto s = SyncDirectory(fs::absolute(root).parent_path()); !s) {
        return Forward(s);
      }
    }
  } else if (ec) {
    return Fail(fmt::format("{}: cannot read: {}", dir, ec.message()));
  } else if (status.type() != fs::file_type::directory) {
    return Fail(fmt::format("{}: expected a product store folder, got a file", dir));
  }

  const fs::path catalog = root / kCatalogName;
  const std::string lock_path = (root / kLockName).string();
  auto open_lock = [&]() -> Result<LockFile> {
    LockFile lock(::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644));
    if (lock.fd() < 0) {
      return Fail(
          fmt::format("{}: cannot open the lock file: {}", lock_path, std::strerror(errno)));
    }
    return lock;
  };
  LockFile lock;
  bool exclusive = false;
  if (!fs::exists(catalog, ec)) {
    // Only a missing or empty folder becomes a store; anything else is somebody's data.
    for (const auto& entry : fs::directory_iterator(root, ec)) {
      const std::string name = entry.path().filename().string();
      if (!IsNewStoreEntry(name)) {
        return Fail(fmt::format(
            "{}: not a product store: there is no {} and the folder holds other things (\"{}\")",
            dir, kCatalogName, name));
      }
    }
    if (ec) return Fail(fmt::format("{}: cannot list: {}", dir, ec.message()));
    if (!options.create_if_missing) {
      return Fail(fmt::format("{}: not a product store: no {}", dir, kCatalogName));
    }
    auto opened = open_lock();
    if (!opened) return Forward(opened);
    lock = std::move(*opened);
    if (!LockExclusively(lock.fd(), options.busy_timeout_ms)) {
      return Fail(fmt::format(
          "{}: cannot lock to make the store: {}", lock_path,
          errno == EWOULDBLOCK
              ? fmt::format("another process held it for {} ms", options.busy_timeout_ms)
              : std::string(std::strerror(errno))));
    }
    exclusive = true;
    // Another process may have made it while this one waited for the lock.
    if (!fs::exists(catalog, ec)) {
      if (auto s = CreateCatalog(root, options.busy_timeout_ms); !s) return Forward(s);
    }
  } else {
    auto opened = open_lock();
    if (!opened) return Forward(opened);
    lock = std::move(*opened);
    exclusive = ::flock(lock.fd(), LOCK_EX | LOCK_NB) == 0;
    if (!exclusive && ::flock(lock.fd(), LOCK_SH) != 0) {
      return Fail(fmt::format("{}: cannot lock: {}", lock_path, std::strerror(errno)));
    }
  }

  // SQLite would take an empty file for an empty database; an empty catalog is a damaged store.
  const fs::file_status catalog_status = fs::status(catalog, ec);
  if (ec || catalog_status.type() != fs::file_type::regular) {
    return Fail(fmt::format("{}: not a product store catalog: {}", catalog.string(),
                            ec ? ec.message() : std::string("not a regular file")));
  }
  if (fs::file_size(catalog, ec) == 0 && !ec) {
    return Fail(fmt::format(
        "{}: the catalog is empty (0 bytes): refused rather than made into a new store; "
        "nothing in {} was changed",
        catalog.string(), dir));
  }
  auto db = Database::Open(catalog.string(), /*create=*/false, options.busy_timeout_ms);
  if (!db) return Forward(db);
  // A file that is not an SQLite database fails at its first read, here.
  auto mode = db->QueryText("PRAGMA journal_mode = WAL");
  if (!mode) {
    return Fail(
        fmt::format("{}: not a product store catalog: {}", catalog.string(), mode.error().message));
  }
  if (*mode != "wal") {
    return Fail(fmt::format("{}: cannot switch the catalog to WAL (journal_mode is \"{}\")",
                            catalog.string(), *mode));
  }
  if (auto s = db->Exec("PRAGMA synchronous = FULL"); !s) return Forward(s);
  // A pass walks the whole queue; with SQLite's default 2 MB page cache a store of 100,000
  // products re-reads most of its pages from the file on every pass.
  if (auto s = db->Exec("PRAGMA cache_size = -65536"); !s) return Forward(s);

  auto impl = std::make_unique<Impl>(dir, options, std::move(lock), std::move(*db));
  if (auto s = CheckCatalog(impl->db, &impl->store_id); !s) return Forward(s);
  if (fs::create_directory(impl->payload_dir, ec) && options.sync_payloads) {
    if (auto s = SyncDirectory(root); !s) return Forward(s);
  }
  if (ec) {
    return Fail(fmt::format("{}: cannot make the payload folder: {}", impl->payload_dir.string(),
                            ec.message()));
  }
  impl->payload_fd = ::open(impl->payload_dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (impl->payload_fd < 0) {
    return Fail(fmt::format("{}: cannot open the payload folder: {}", impl->payload_dir.string(),
                            std::strerror(errno)));
  }
  if (auto s = impl->Prepare(); !s) return Forward(s);
  if (exclusive) {
    if (auto s = impl->RecoverInterruptedPuts(); !s) return Forward(s);
    if (::flock(impl->lock.fd(), LOCK_SH) != 0) {
      return Fail(fmt::format("{}: cannot lock: {}", lock_path, std::strerror(errno)));
    }
  }
  return ProductStore(std::move(impl));
}

ProductStore::ProductStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ProductStore::ProductStore(ProductStore&& other) noexcept = default;
ProductStore& ProductStore::operator=(ProductStore&& other) noexcept = default;
ProductStore::~ProductStore() = default;

const std::string& ProductStore::dir() const { return impl_->dir; }
const std::string& ProductStore::store_id() const { return impl_->store_id; }
std::int64_t ProductStore::interrupted_puts_cleaned() const {
  return impl_->interrupted_puts_cleaned;
}
const std::vector<QuarantinedFile>& ProductStore::quarantined() const { return impl_->quarantined; }

Status ProductStore::Put(const DataProduct& product, std::span<const std::uint8_t> payload) {
  const ProductToPut one{product, payload};
  return PutBatch(std::span<const ProductToPut>(&one, 1));
}

Status ProductStore::Put(const DataProduct& product, std::string_view payload) {
  return Put(product, std::span<const std::uint8_t>(
                          reinterpret_cast<const std::uint8_t*>(payload.data()), payload.size()));
}

Status ProductStore::PutBatch(std::span<const ProductToPut> products) {
  Impl& m = *impl_;
  std::unordered_set<std::string_view> batch_ids;
  for (const auto& p : products) {
    if (auto s = ValidateProduct(p.product, p.payload.size()); !s) {
      return Fail(fmt::format("{}: {}", m.dir, s.error().message));
    }
    if (!batch_ids.insert(p.product.id).second) {
      return Fail(
          fmt::format("{}: product \"{}\": listed twice in one batch", m.dir, p.product.id));
    }
    m.find_seq.Bind(1, std::string_view(p.product.id));
    auto row = m.find_seq.Step();
    m.find_seq.Reset();
    if (!row) return Forward(row);
    if (*row) {
      return Fail(
          fmt::format("{}: product \"{}\": already in the store (ids are unique; a "
                      "product is stored once)",
                      m.dir, p.product.id));
    }
  }
  // The capacity, before anything is written: a refused batch changes nothing. Checked here, not
  // in the rows' transaction, so another process's Put at the same moment may go past it by
  // its own size; the mission is the store's only writer.
  if (!products.empty()) {
    std::uint64_t incoming = 0;
    for (const auto& p : products) incoming += p.payload.size();
    auto fits = m.Fits(incoming);
    if (!fits) return Forward(fits);
    if (!*fits) {
      const std::string what =
          products.size() == 1
              ? fmt::format("product \"{}\" ({} bytes)", products[0].product.id, incoming)
              : fmt::format("a batch of {} products from \"{}\" ({} bytes)", products.size(),
                            products[0].product.id, incoming);
      return Fail(fmt::format(
          "{}: store full: {} does not fit: {} of its capacity of {} bytes are held; nothing "
          "was stored, nothing held was changed",
          m.dir, what, m.StoredBytes().value_or(0), *m.options.capacity_bytes));
    }
  }

  // 1. The payload names, pending: whatever a kill leaves under them is provably the store's.
  std::vector<std::string> names;
  names.reserve(products.size());
  for (const auto& p : products) {
    names.push_back(PayloadFileName(p.product.id, Mix64(m.name_salt + ++m.name_counter)));
  }
  auto set_pending = [&](Statement& stmt) -> Status {
    Transaction tx(m.db);
    if (auto s = tx.Begin(); !s) return s;
    for (const auto& name : names) {
      stmt.Reset();
      stmt.Bind(1, std::string_view(name));
      auto s = stmt.Run();
      stmt.Reset();
      if (!s) return s;
    }
    return tx.Commit();
  };
  if (auto s = set_pending(m.add_pending); !s) return s;
  std::size_t written_count = 0;
  // After a failure: the files written so far, then their pending names (a kill in between
  // leaves the names, so the next Open finishes the job).
  auto undo = [&] {
    for (std::size_t i = 0; i < written_count; ++i) {
      ::unlinkat(m.payload_fd, names[i].c_str(), 0);
    }
    (void)set_pending(m.drop_pending);
  };

  // 2. Payloads, each complete under its final name before any row names it.
  for (const auto& p : products) {
    auto s = data_internal::WritePayloadFile(m.payload_dir, names[written_count], p.payload,
                                             m.options.sync_payloads);
    if (!s) {
      undo();
      return Fail(fmt::format("product \"{}\": {}", p.product.id, s.error().message));
    }
    ++written_count;
  }
  if (m.options.sync_payloads) {
    if (auto s = SyncDirectory(m.payload_dir); !s) {
      undo();
      return s;
    }
  }

  // 3. The rows, and the names no longer pending, in one transaction: durable at COMMIT
  // (synchronous=FULL).
  Status written = [&]() -> Status {
    Transaction tx(m.db);
    if (auto s = tx.Begin(); !s) return s;
    for (std::size_t i = 0; i < products.size(); ++i) {
      const DataProduct& p = products[i].product;
      Statement& ins = m.insert;
      ins.Reset();
      ins.Bind(1, std::string_view(p.id))
          .Bind(2, std::string_view(ProductKindName(p.kind)))
          .Bind(3, static_cast<std::int64_t>(products[i].payload.size()))
          .Bind(4, p.value)
          .Bind(5, p.created_s);
      if (p.location) {
        ins.Bind(6, p.location->lat_deg).Bind(7, p.location->lon_deg).Bind(8, p.location->alt_m);
      } else {
        ins.BindNull(6).BindNull(7).BindNull(8);
      }
      ins.Bind(9, std::string_view(p.provenance))
          .Bind(10, std::string_view(names[i]))
          .Bind(11, static_cast<std::int64_t>(data_internal::Crc32(products[i].payload)));
      auto s = ins.Run();
      ins.Reset();
      if (!s) return Fail(fmt::format("product \"{}\": {}", p.id, s.error().message));
      m.drop_pending.Reset();
      m.drop_pending.Bind(1, std::string_view(names[i]));
      s = m.drop_pending.Run();
      m.drop_pending.Reset();
      if (!s) return s;
    }
    return tx.Commit();
  }();
  if (!written) undo();
  return written;
}

Result<StoredProduct> ProductStore::Get(std::string_view id) const {
  Impl& m = *impl_;
  m.get_by_id.Bind(1, id);
  return m.LookUp(m.get_by_id,
                  [&] { return fmt::format("{}: product \"{}\": not in the store", m.dir, id); });
}

Result<std::vector<std::uint8_t>> ProductStore::ReadPayload(std::string_view id) const {
  auto stored = Get(id);
  if (!stored) return Forward(stored);
  if (auto fault = impl_->PayloadFault(*stored)) {
    return Fail(fmt::format("{}: product \"{}\": {}", stored->payload_file, id, *fault));
  }
  return std::vector<std::uint8_t>(impl_->scratch);
}

Result<std::vector<std::string>> ProductStore::Ids() const {
  return impl_->db.QueryColumn("SELECT id FROM products ORDER BY seq");
}

Result<std::int64_t> ProductStore::Count() const { return impl_->CountWhere(""); }

Result<std::uint64_t> ProductStore::StoredBytes() const { return impl_->StoredBytes(); }

std::optional<std::uint64_t> ProductStore::capacity_bytes() const {
  return impl_->options.capacity_bytes;
}

Result<bool> ProductStore::Fits(std::uint64_t bytes) const { return impl_->Fits(bytes); }

Status ProductStore::SetCapacityBytes(std::optional<std::uint64_t> capacity_bytes) {
  ProductStoreOptions changed = impl_->options;
  changed.capacity_bytes = capacity_bytes;
  if (auto s = changed.Validate(); !s)
    return Fail(fmt::format("{}: {}", impl_->dir, s.error().message));
  impl_->options = changed;
  return Ok();
}

Result<std::int64_t> ProductStore::UnsentCount() const {
  return impl_->CountWhere(" WHERE sent_pass = 0");
}

Status ProductStore::SetValue(std::string_view id, double value) {
  const ValueUpdate update{std::string(id), value};
  return SetValues(std::span<const ValueUpdate>(&update, 1));
}

Status ProductStore::SetValues(std::span<const ValueUpdate> updates) {
  Impl& m = *impl_;
  for (const auto& u : updates) {
    if (!std::isfinite(u.value) || u.value < 0) {
      return Fail(fmt::format("{}: product \"{}\": value: expected a finite number >= 0, got {}",
                              m.dir, u.id, u.value));
    }
  }
  Transaction tx(m.db);
  if (auto s = tx.Begin(); !s) return s;
  for (const auto& u : updates) {
    m.set_value.Reset();
    m.set_value.Bind(1, u.value).Bind(2, std::string_view(u.id));
    auto s = m.set_value.Run();
    m.set_value.Reset();
    if (!s) return s;
    if (m.db.Changes() == 0) {
      return Fail(fmt::format("{}: product \"{}\": not in the store", m.dir, u.id));
    }
  }
  return tx.Commit();
}

Result<std::vector<StoredProduct>> ProductStore::Queue(std::int64_t limit) const {
  Impl& m = *impl_;
  Statement& q = m.queue_full;
  q.Reset();
  q.Bind(1, limit < 0 ? std::int64_t{-1} : limit);
  std::vector<StoredProduct> out;
  for (;;) {
    auto row = q.Step();
    if (!row) return Forward(row);
    if (!*row) break;
    auto p = m.RowToProduct(q);
    if (!p) {
      q.Reset();
      return Forward(p);
    }
    out.push_back(std::move(*p));
  }
  q.Reset();
  return out;
}

Result<DownlinkPass> ProductStore::PlanPass(std::uint64_t budget_bytes) {
  Impl& m = *impl_;
  if (budget_bytes > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    return Fail(fmt::format("budget_bytes: expected at most {}, got {}",
                            std::numeric_limits<std::int64_t>::max(), budget_bytes));
  }
  DownlinkPass pass;
  pass.store_id = m.store_id;
  pass.budget_bytes = budget_bytes;
  std::vector<std::int64_t> selected_seqs;
  {
    // One read snapshot for the walk; writers (a Put, an ack) are not held up by it.
    Transaction snapshot(m.db);
    if (auto s = snapshot.Begin("DEFERRED"); !s) return Forward(s);
    std::uint64_t remaining = budget_bytes;
    std::int64_t unsent = 0;
    Statement& walk = m.queue_walk;
    walk.Reset();
    for (;;) {
      auto row = walk.Step();
      if (!row) return Forward(row);
      if (!*row) break;
      ++unsent;
      const std::int64_t seq = walk.Int(0);
      const auto bytes = static_cast<std::uint64_t>(walk.Int(1));
      if (bytes > remaining) {
        if (bytes > budget_bytes) ++pass.oversize_count;
        continue;
      }
      m.get_by_seq.Bind(1, seq);
      auto stored = m.LookUp(m.get_by_seq,
                             [&] { return fmt::format("{}: row {} vanished", m.catalog(), seq); });
      if (!stored) {
        walk.Reset();
        return Forward(stored);
      }
      if (m.options.verify_payloads_in_pass) {
        if (auto fault = m.PayloadFault(*stored)) {
          pass.skipped_corrupt.push_back({stored->product.id, stored->payload_file, *fault});
          continue;
        }
      }
      remaining -= bytes;
      pass.total_bytes += bytes;
      selected_seqs.push_back(seq);
      const DataProduct& p = stored->product;
      pass.selected.push_back({p.id, p.kind, p.bytes, p.value, p.created_s, stored->crc32});
    }
    walk.Reset();
    pass.deferred_count = unsent - static_cast<std::int64_t>(pass.selected.size()) -
                          static_cast<std::int64_t>(pass.skipped_corrupt.size());
    if (auto s = snapshot.Commit(); !s) return Forward(s);
  }

  // The record of the pass, so its acknowledgement can be checked.
  Transaction tx(m.db);
  if (auto s = tx.Begin(); !s) return Forward(s);
  m.insert_pass.Reset();
  const std::string skipped = SkippedRecord(pass.skipped_corrupt);
  m.insert_pass.Bind(1, static_cast<std::int64_t>(budget_bytes))
      .Bind(2, static_cast<std::int64_t>(pass.total_bytes))
      .Bind(3, static_cast<std::int64_t>(pass.selected.size()))
      .Bind(4, pass.deferred_count)
      .Bind(5, pass.oversize_count)
      .Bind(6, std::string_view(skipped));
  auto inserted = m.insert_pass.Run();
  m.insert_pass.Reset();
  if (!inserted) return Forward(inserted);
  pass.pass = m.db.LastInsertRowid();
  for (std::size_t i = 0; i < selected_seqs.size(); ++i) {
    m.insert_item.Reset();
    m.insert_item.Bind(1, pass.pass)
        .Bind(2, selected_seqs[i])
        .Bind(3, static_cast<std::int64_t>(i))
        .Bind(4, pass.selected[i].value);
    auto s = m.insert_item.Run();
    m.insert_item.Reset();
    if (!s) return Forward(s);
  }
  if (auto s = tx.Commit(); !s) return Forward(s);
  return pass;
}

Result<AckReport> ProductStore::Acknowledge(const DownlinkAck& ack) {
  Impl& m = *impl_;
  const DownlinkPass& manifest = ack.manifest;
  if (manifest.store_id != m.store_id) {
    return Fail(fmt::format("{}: store_id: expected \"{}\" (the store in {}), got \"{}\"",
                            ack.source, m.store_id, m.dir, manifest.store_id));
  }
  // A field of the manifest that differs from the store's record: the ack is refused.
  auto mismatch = [&](const std::string& field, const auto& expected, const auto& got) {
    return Fail(fmt::format("{}: {}: expected {} (as the store in {} recorded it), got {}",
                            ack.source, field, expected, m.dir, got));
  };
  Transaction tx(m.db);
  if (auto s = tx.Begin(); !s) return Forward(s);
  m.find_pass.Reset();
  m.find_pass.Bind(1, manifest.pass);
  auto pass_row = m.find_pass.Step();
  if (!pass_row) return Forward(pass_row);
  if (!*pass_row) {
    m.find_pass.Reset();
    auto last = m.db.QueryText("SELECT coalesce(max(pass), 0) FROM passes");
    return Fail(fmt::format("{}: pass: expected a pass the store in {} made (1 to {}), got {}",
                            ack.source, m.dir, last ? *last : "?", manifest.pass));
  }
  const auto budget = static_cast<std::uint64_t>(m.find_pass.Int(0));
  const auto total = static_cast<std::uint64_t>(m.find_pass.Int(1));
  const std::int64_t deferred = m.find_pass.Int(2);
  const std::int64_t oversize = m.find_pass.Int(3);
  const std::string skipped = m.find_pass.Text(4);
  m.find_pass.Reset();
  if (manifest.budget_bytes != budget) {
    return mismatch("budget_bytes", budget, manifest.budget_bytes);
  }
  if (manifest.total_bytes != total) return mismatch("total_bytes", total, manifest.total_bytes);
  if (manifest.deferred_count != deferred) {
    return mismatch("deferred_count", deferred, manifest.deferred_count);
  }
  if (manifest.oversize_count != oversize) {
    return mismatch("oversize_count", oversize, manifest.oversize_count);
  }
  if (const std::string got = SkippedRecord(manifest.skipped_corrupt); got != skipped) {
    return mismatch("skipped_corrupt", skipped, got);
  }

  AckReport report;
  report.pass = manifest.pass;
  std::vector<std::int64_t> to_mark;
  for (std::size_t i = 0; i < manifest.selected.size(); ++i) {
    const ManifestItem& item = manifest.selected[i];
    const std::string at = fmt::format("selected[{}]", i);
    m.find_acked.Reset();
    m.find_acked.Bind(1, std::string_view(item.id));
    auto row = m.find_acked.Step();
    if (!row) return Forward(row);
    if (!*row) {
      m.find_acked.Reset();
      return Fail(fmt::format("{}: {}.id: no product \"{}\" in the store in {}", ack.source, at,
                              item.id, m.dir));
    }
    const std::int64_t seq = m.find_acked.Int(0);
    const std::int64_t sent_pass = m.find_acked.Int(1);
    const std::string kind = m.find_acked.Text(2);
    const auto bytes = static_cast<std::uint64_t>(m.find_acked.Int(3));
    const double created_s = m.find_acked.Real(4);
    const auto crc32 = static_cast<std::uint32_t>(m.find_acked.Int(5));
    m.find_acked.Reset();
    m.find_item.Reset();
    m.find_item.Bind(1, manifest.pass).Bind(2, seq);
    auto in_pass = m.find_item.Step();
    if (!in_pass) return Forward(in_pass);
    const double value = *in_pass ? m.find_item.Real(0) : 0;
    m.find_item.Reset();
    if (!*in_pass) {
      return Fail(fmt::format("{}: {}.id: product \"{}\" was not selected in pass {}", ack.source,
                              at, item.id, manifest.pass));
    }
    const std::string product = fmt::format("{} (product \"{}\")", at, item.id);
    if (kind != ProductKindName(item.kind)) {
      return mismatch(product + ".kind", kind, ProductKindName(item.kind));
    }
    if (bytes != item.bytes) return mismatch(product + ".bytes", bytes, item.bytes);
    if (crc32 != item.crc32) {
      return mismatch(product + ".crc32", fmt::format("{:08x}", crc32),
                      fmt::format("{:08x}", item.crc32));
    }
    if (created_s != item.created_s) {
      return mismatch(product + ".created_s", created_s, item.created_s);
    }
    if (value != item.value) return mismatch(product + ".value", value, item.value);
    if (sent_pass != 0) {
      ++report.already_sent;
    } else {
      to_mark.push_back(seq);
    }
  }
  // Every field checked: only now is anything marked (the transaction makes it all or nothing).
  for (const std::int64_t seq : to_mark) {
    m.mark_sent.Reset();
    m.mark_sent.Bind(1, manifest.pass).Bind(2, seq);
    auto s = m.mark_sent.Run();
    m.mark_sent.Reset();
    if (!s) return Forward(s);
    ++report.marked_sent;
  }
  if (auto s = tx.Commit(); !s) return Forward(s);
  return report;
}

Result<StoreCheckReport> ProductStore::Check() const {
  Impl& m = *impl_;
  StoreCheckReport report;
  auto findings = m.db.QueryColumn("PRAGMA integrity_check");
  if (!findings) return Forward(findings);
  report.integrity = fmt::format("{}", fmt::join(*findings, "; "));
  auto stmt = m.db.Prepare(fmt::format("SELECT {} FROM products ORDER BY seq", kProductColumns));
  if (!stmt) return Forward(stmt);
  for (;;) {
    auto row = stmt->Step();
    if (!row) return Forward(row);
    if (!*row) break;
    auto stored = m.RowToProduct(*stmt);
    if (!stored) return Forward(stored);
    ++report.products;
    if (auto fault = m.PayloadFault(*stored)) {
      report.bad_payloads.push_back({stored->product.id, stored->payload_file, *fault});
    }
  }
  auto orphans = m.Orphans();
  if (!orphans) return Forward(orphans);
  for (const auto& path : *orphans) report.orphan_files.push_back(path.string());
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(m.dir) / kQuarantineDirName, ec)) {
    report.quarantined_files.push_back(entry.path().string());
  }
  std::sort(report.quarantined_files.begin(), report.quarantined_files.end());
  return report;
}

}  // namespace aeroasis
