#include "aeroasis/data/product_store.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <system_error>
#include <unordered_set>
#include <utility>

#include "aeroasis/core/geodesy.hpp"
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
constexpr int kSchemaVersion = 1;
constexpr const char* kCatalogName = "catalog.sqlite";
constexpr const char* kPayloadDirName = "payloads";
constexpr const char* kLockName = "store.lock";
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
  selected INTEGER NOT NULL);
CREATE TABLE pass_items(
  pass INTEGER NOT NULL,
  seq INTEGER NOT NULL,
  position INTEGER NOT NULL,
  PRIMARY KEY (pass, seq)) WITHOUT ROWID;
)sql";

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

Status ProductStoreOptions::Validate() const {
  if (busy_timeout_ms < 0) {
    return Fail(fmt::format("ProductStoreOptions: busy_timeout_ms: expected >= 0, got {}",
                            busy_timeout_ms));
  }
  return Ok();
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
  std::int64_t orphans_removed = 0;
  std::uint64_t name_salt;
  std::uint64_t name_counter = 0;
  std::string payload_prefix;         // payload_dir and a '/', for building payload paths fast
  std::vector<std::uint8_t> scratch;  // payload read buffer, reused
  int payload_fd = -1;                // payload_dir, open: payloads are read relative to it
  LockFile lock;  // released after the database closes (members go in reverse order)
  Database db;
  // Prepared statements: declared after db, so finalized before it closes.
  Statement find_seq;     // id -> seq, sent_pass
  Statement insert;       // a product row
  Statement get_by_id;    // id -> full row
  Statement get_by_seq;   // seq -> full row
  Statement set_value;    // value, id
  Statement queue_walk;   // unsent (seq, bytes) in send order
  Statement queue_full;   // unsent full rows in send order, LIMIT ?
  Statement insert_pass;  // budget, total, selected
  Statement insert_item;  // pass, seq, position
  Statement find_pass;    // pass -> 1
  Statement find_item;    // pass, seq -> 1
  Statement mark_sent;    // pass, seq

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
         "INSERT INTO passes(budget_bytes, total_bytes, selected) VALUES (?1, ?2, ?3)"},
        {&insert_item, "INSERT INTO pass_items(pass, seq, position) VALUES (?1, ?2, ?3)"},
        {&find_pass, "SELECT 1 FROM passes WHERE pass = ?1"},
        {&find_item, "SELECT 1 FROM pass_items WHERE pass = ?1 AND seq = ?2"},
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

  Result<std::int64_t> CountWhere(const char* where) {
    auto text = db.QueryText(fmt::format("SELECT count(*) FROM products{}", where));
    if (!text) return Forward(text);
    return std::stoll(*text);
  }

  // Payload folder files no catalog row names: what a Put killed between its rename and its
  // commit leaves, or a temporary file.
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
    return orphans;
  }

  // Only called while holding the lock exclusively: nobody else can be between a rename and a
  // commit.
  Status RemoveOrphans() {
    auto orphans = Orphans();
    if (!orphans) return Forward(orphans);
    std::error_code ec;
    for (const auto& path : *orphans) orphans_removed += fs::remove(path, ec) ? 1 : 0;
    if (orphans_removed > 0 && options.sync_payloads) {
      return data_internal::SyncDirectory(payload_dir);
    }
    return Ok();
  }
};

namespace {

// Makes the schema in an empty catalog, or checks that an existing one is a product store's.
Status InitializeCatalog(Database& db, std::string* store_id) {
  auto tables = db.QueryText("SELECT count(*) FROM sqlite_schema");
  if (!tables) return Forward(tables);
  if (*tables == "0") {
    Transaction tx(db);
    if (auto s = tx.Begin(); !s) return s;
    // Another process may have made it between the count and the lock.
    auto again = db.QueryText("SELECT count(*) FROM sqlite_schema");
    if (!again) return Forward(again);
    if (*again == "0") {
      if (auto s = db.Exec(kSchema); !s) return s;
      auto meta = db.Prepare("INSERT INTO meta(key, value) VALUES (?1, ?2)");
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
    }
    if (auto s = tx.Commit(); !s) return s;
  }
  auto has_meta =
      db.QueryText("SELECT count(*) FROM sqlite_schema WHERE type = 'table' AND name = 'meta'");
  if (!has_meta) return Forward(has_meta);
  if (*has_meta != "1") {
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
  auto id = db.QueryText("SELECT value FROM meta WHERE key = 'store_id'");
  if (!id) return Forward(id);
  if (id->empty()) return Fail(fmt::format("{}: meta.store_id: missing", db.path()));
  *store_id = *id;
  return Ok();
}

// The names a folder being made into a store may already hold (a store whose first Open was
// killed before its catalog was made).
bool IsStoreEntry(const std::string& name) { return name == kLockName || name == kPayloadDirName; }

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
      if (auto s = data_internal::SyncDirectory(fs::absolute(root).parent_path()); !s) {
        return Forward(s);
      }
    }
  } else if (ec) {
    return Fail(fmt::format("{}: cannot read: {}", dir, ec.message()));
  } else if (status.type() != fs::file_type::directory) {
    return Fail(fmt::format("{}: expected a product store folder, got a file", dir));
  }

  const fs::path catalog = root / kCatalogName;
  const bool has_catalog = fs::exists(catalog, ec);
  if (!has_catalog) {
    for (const auto& entry : fs::directory_iterator(root, ec)) {
      const std::string name = entry.path().filename().string();
      if (!IsStoreEntry(name)) {
        return Fail(fmt::format(
            "{}: not a product store: there is no {} and the folder holds other things (\"{}\")",
            dir, kCatalogName, name));
      }
    }
    if (!options.create_if_missing) {
      return Fail(fmt::format("{}: not a product store: no {}", dir, kCatalogName));
    }
  }

  const std::string lock_path = (root / kLockName).string();
  LockFile lock(::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644));
  if (lock.fd() < 0) {
    return Fail(fmt::format("{}: cannot open the lock file: {}", lock_path, std::strerror(errno)));
  }
  const bool exclusive = ::flock(lock.fd(), LOCK_EX | LOCK_NB) == 0;
  if (!exclusive && ::flock(lock.fd(), LOCK_SH) != 0) {
    return Fail(fmt::format("{}: cannot lock: {}", lock_path, std::strerror(errno)));
  }

  auto db = Database::Open(catalog.string(), options.create_if_missing, options.busy_timeout_ms);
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
  if (auto s = InitializeCatalog(impl->db, &impl->store_id); !s) return Forward(s);
  if (!has_catalog && options.sync_payloads) {
    if (auto s = data_internal::SyncDirectory(root); !s) return Forward(s);
  }
  if (fs::create_directory(impl->payload_dir, ec) && options.sync_payloads) {
    if (auto s = data_internal::SyncDirectory(root); !s) return Forward(s);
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
    if (auto s = impl->RemoveOrphans(); !s) return Forward(s);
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
std::int64_t ProductStore::orphans_removed() const { return impl_->orphans_removed; }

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

  // 1. Payloads, each complete under its final name before any row names it.
  std::vector<std::string> names;
  names.reserve(products.size());
  auto remove_written = [&] {
    std::error_code ec;
    for (const auto& name : names) fs::remove(m.payload_dir / name, ec);
  };
  for (const auto& p : products) {
    names.push_back(PayloadFileName(p.product.id, Mix64(m.name_salt + ++m.name_counter)));
    auto s = data_internal::WritePayloadFile(m.payload_dir, names.back(), p.payload,
                                             m.options.sync_payloads);
    if (!s) {
      names.pop_back();
      remove_written();
      return Fail(fmt::format("product \"{}\": {}", p.product.id, s.error().message));
    }
  }
  if (m.options.sync_payloads) {
    if (auto s = data_internal::SyncDirectory(m.payload_dir); !s) {
      remove_written();
      return s;
    }
  }

  // 2. The rows, in one transaction: durable at COMMIT (synchronous=FULL).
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
    }
    return tx.Commit();
  }();
  if (!written) remove_written();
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
  m.insert_pass.Bind(1, static_cast<std::int64_t>(budget_bytes))
      .Bind(2, static_cast<std::int64_t>(pass.total_bytes))
      .Bind(3, static_cast<std::int64_t>(pass.selected.size()));
  auto inserted = m.insert_pass.Run();
  m.insert_pass.Reset();
  if (!inserted) return Forward(inserted);
  pass.pass = m.db.LastInsertRowid();
  for (std::size_t i = 0; i < selected_seqs.size(); ++i) {
    m.insert_item.Reset();
    m.insert_item.Bind(1, pass.pass)
        .Bind(2, selected_seqs[i])
        .Bind(3, static_cast<std::int64_t>(i));
    auto s = m.insert_item.Run();
    m.insert_item.Reset();
    if (!s) return Forward(s);
  }
  if (auto s = tx.Commit(); !s) return Forward(s);
  return pass;
}

Result<AckReport> ProductStore::Acknowledge(const DownlinkAck& ack) {
  Impl& m = *impl_;
  if (ack.store_id != m.store_id) {
    return Fail(fmt::format("{}: store_id: expected \"{}\" (the store in {}), got \"{}\"",
                            ack.source, m.store_id, m.dir, ack.store_id));
  }
  Transaction tx(m.db);
  if (auto s = tx.Begin(); !s) return Forward(s);
  m.find_pass.Reset();
  m.find_pass.Bind(1, ack.pass);
  auto pass_row = m.find_pass.Step();
  m.find_pass.Reset();
  if (!pass_row) return Forward(pass_row);
  if (!*pass_row) {
    auto last = m.db.QueryText("SELECT coalesce(max(pass), 0) FROM passes");
    return Fail(fmt::format("{}: pass: expected a pass the store in {} made (1 to {}), got {}",
                            ack.source, m.dir, last ? *last : "?", ack.pass));
  }
  AckReport report;
  report.pass = ack.pass;
  for (std::size_t i = 0; i < ack.ids.size(); ++i) {
    const std::string& id = ack.ids[i];
    m.find_seq.Reset();
    m.find_seq.Bind(1, std::string_view(id));
    auto row = m.find_seq.Step();
    const std::int64_t seq = row && *row ? m.find_seq.Int(0) : 0;
    const std::int64_t sent_pass = row && *row ? m.find_seq.Int(1) : 0;
    m.find_seq.Reset();
    if (!row) return Forward(row);
    if (!*row) {
      return Fail(fmt::format("{}: selected[{}].id: no product \"{}\" in the store in {}",
                              ack.source, i, id, m.dir));
    }
    m.find_item.Reset();
    m.find_item.Bind(1, ack.pass).Bind(2, seq);
    auto item = m.find_item.Step();
    m.find_item.Reset();
    if (!item) return Forward(item);
    if (!*item) {
      return Fail(fmt::format("{}: selected[{}].id: product \"{}\" was not selected in pass {}",
                              ack.source, i, id, ack.pass));
    }
    if (sent_pass != 0) {
      ++report.already_sent;
      continue;
    }
    m.mark_sent.Reset();
    m.mark_sent.Bind(1, ack.pass).Bind(2, seq);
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
  return report;
}

}  // namespace aeroasis
