// The product store: round trips, uniqueness, checksums, bad input and orphan recovery.
#include "aeroasis/data/product_store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "data/store_test_util.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::FlipByte;
using testing::MakePayload;
using testing::MakeProduct;

class ProductStoreTest : public testing::StoreTest {};

std::string AsString(const std::vector<std::uint8_t>& bytes) {
  return std::string(bytes.begin(), bytes.end());
}

TEST_F(ProductStoreTest, PutThenGetRoundTripsEveryFieldAndSurvivesReopen) {
  DataProduct p = MakeProduct("nav-0042/thumb", 3.25, 125.5, ProductKind::kThumbnail);
  p.location = GeoPoint{34.6, -117.38, 850.0};
  p.provenance = "navigation camera, frame 42";
  const std::string payload = MakePayload(5000);
  std::string store_id;
  {
    auto store = ProductStore::Open(store_dir());
    ASSERT_TRUE(store) << store.error().message;
    store_id = store->store_id();
    EXPECT_EQ(store_id.size(), 32u);
    ASSERT_TRUE(store->Put(p, payload)) << "bytes = 0 takes the payload's size";
    ASSERT_TRUE(store->Put(MakeProduct("summary-1", 1, 0, ProductKind::kSummary), "{}"));
  }
  auto store = ProductStore::Open(store_dir());
  ASSERT_TRUE(store) << store.error().message;
  EXPECT_EQ(store->store_id(), store_id) << "the id is the store's, not the session's";
  auto got = store->Get("nav-0042/thumb");
  ASSERT_TRUE(got) << got.error().message;
  EXPECT_EQ(got->product.id, p.id);
  EXPECT_EQ(got->product.kind, ProductKind::kThumbnail);
  EXPECT_EQ(got->product.bytes, 5000u);
  EXPECT_EQ(got->product.value, 3.25);
  EXPECT_EQ(got->product.created_s, 125.5);
  ASSERT_TRUE(got->product.location);
  EXPECT_EQ(got->product.location->lat_deg, 34.6);
  EXPECT_EQ(got->product.location->lon_deg, -117.38);
  EXPECT_EQ(got->product.location->alt_m, 850.0);
  EXPECT_EQ(got->product.provenance, p.provenance);
  EXPECT_EQ(got->sent_in_pass, 0);
  EXPECT_TRUE(fs::exists(got->payload_file));
  EXPECT_EQ(fs::path(got->payload_file).parent_path().filename(), "payloads");
  auto bytes = store->ReadPayload("nav-0042/thumb");
  ASSERT_TRUE(bytes) << bytes.error().message;
  EXPECT_EQ(AsString(*bytes), payload);
  EXPECT_FALSE(store->Get("summary-1")->product.location);
  EXPECT_EQ(store->Ids().value(), (std::vector<std::string>{"nav-0042/thumb", "summary-1"}));
  EXPECT_EQ(store->Count().value(), 2);
  auto check = store->Check();
  ASSERT_TRUE(check);
  EXPECT_TRUE(check->ok()) << check->integrity;
  EXPECT_EQ(check->products, 2);
  EXPECT_TRUE(check->orphan_files.empty());
}

TEST_F(ProductStoreTest, CatalogIsWalWithItsTablesAndPassesIntegrityCheck) {
  {
    auto store = ProductStore::Open(store_dir());
    ASSERT_TRUE(store) << store.error().message;
    ASSERT_TRUE(store->Put(MakeProduct("a", 1, 0), "abc"));
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((fs::path(store_dir()) / "catalog.sqlite").c_str(), &db), SQLITE_OK);
  auto text = [&](const char* sql) {
    sqlite3_stmt* stmt = nullptr;
    sqlite3_prepare_v2(db, sql, -1, &stmt, nullptr);
    std::string out;
    if (sqlite3_step(stmt) == SQLITE_ROW) {
      out = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0));
    }
    sqlite3_finalize(stmt);
    return out;
  };
  EXPECT_EQ(text("PRAGMA journal_mode"), "wal");
  EXPECT_EQ(text("PRAGMA integrity_check"), "ok");
  EXPECT_EQ(text("SELECT crc32 FROM products WHERE id = 'a'"),
            std::to_string(0x352441c2u));  // CRC-32 of "abc"
  sqlite3_close(db);
}

TEST_F(ProductStoreTest, RejectsADuplicateIdAndKeepsTheFirst) {
  auto store = ProductStore::Open(store_dir());
  ASSERT_TRUE(store) << store.error().message;
  ASSERT_TRUE(store->Put(MakeProduct("img-1", 5, 10), "first"));
  auto again = store->Put(MakeProduct("img-1", 9, 20), "second payload");
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("\"img-1\""), std::string::npos) << again.error().message;
  EXPECT_NE(again.error().message.find("already in the store"), std::string::npos);
  EXPECT_EQ(store->Count().value(), 1);
  EXPECT_EQ(store->Get("img-1")->product.value, 5);
  EXPECT_EQ(AsString(store->ReadPayload("img-1").value()), "first");
  EXPECT_TRUE(store->Check()->orphan_files.empty()) << "no payload written for the rejected Put";
}

TEST_F(ProductStoreTest, BatchIsAllOrNothing) {
  auto store = ProductStore::Open(store_dir());
  ASSERT_TRUE(store) << store.error().message;
  ASSERT_TRUE(store->Put(MakeProduct("old", 1, 0), "x"));
  const std::string a = "aaaa", b = "bbbbbb";
  auto span = [](const std::string& s) {
    return std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
  };
  std::vector<ProductToPut> batch = {{MakeProduct("new-1", 1, 1), span(a)},
                                     {MakeProduct("old", 1, 2), span(b)}};
  EXPECT_FALSE(store->PutBatch(batch));
  batch[1].product.id = "new-1";
  EXPECT_FALSE(store->PutBatch(batch)) << "an id twice in one batch";
  EXPECT_EQ(store->Count().value(), 1);
  batch[1].product.id = "new-2";
  ASSERT_TRUE(store->PutBatch(batch));
  EXPECT_EQ(AsString(store->ReadPayload("new-2").value()), b);
  EXPECT_EQ(store->Count().value(), 3);
  EXPECT_TRUE(store->Check()->orphan_files.empty());
}

TEST_F(ProductStoreTest, RejectsBadProductsNamingTheField) {
  auto store = ProductStore::Open(store_dir());
  ASSERT_TRUE(store) << store.error().message;
  auto expect_error = [&](const DataProduct& p, const std::string& payload,
                          const std::string& field) {
    auto s = store->Put(p, payload);
    ASSERT_FALSE(s) << field;
    EXPECT_NE(s.error().message.find(field), std::string::npos) << s.error().message;
  };
  DataProduct p = MakeProduct("p", 1, 0);
  p.bytes = 10;
  expect_error(p, "123", "bytes: expected the payload size (3), got 10");
  expect_error(MakeProduct("p", -1, 0), "x", "value:");
  expect_error(MakeProduct("p", std::nan(""), 0), "x", "value:");
  expect_error(MakeProduct("p", 1, std::numeric_limits<double>::infinity()), "x", "created_s:");
  expect_error(MakeProduct("", 1, 0), "x", "id:");
  expect_error(MakeProduct("bad\nid", 1, 0), "x", "id:");
  p = MakeProduct("p", 1, 0);
  p.location = GeoPoint{95, 0, 0};
  expect_error(p, "x", "location:");
  EXPECT_EQ(store->Count().value(), 0);
}

TEST_F(ProductStoreTest, ChecksumDetectsACorruptedPayloadNamingProductAndFile) {
  auto store = ProductStore::Open(store_dir());
  ASSERT_TRUE(store) << store.error().message;
  ASSERT_TRUE(store->Put(MakeProduct("good", 1, 0), MakePayload(300, 1)));
  ASSERT_TRUE(store->Put(MakeProduct("flipped", 1, 0), MakePayload(300, 2)));
  ASSERT_TRUE(store->Put(MakeProduct("truncated", 1, 0), MakePayload(300, 3)));
  ASSERT_TRUE(store->Put(MakeProduct("gone", 1, 0), MakePayload(300, 4)));
  const std::string flipped = store->Get("flipped")->payload_file;
  FlipByte(flipped, 123);
  fs::resize_file(store->Get("truncated")->payload_file, 200);
  const std::string gone = store->Get("gone")->payload_file;
  fs::remove(gone);

  EXPECT_TRUE(store->ReadPayload("good"));
  auto bad = store->ReadPayload("flipped");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find(flipped), std::string::npos) << bad.error().message;
  EXPECT_NE(bad.error().message.find("\"flipped\""), std::string::npos);
  EXPECT_NE(bad.error().message.find("checksum mismatch"), std::string::npos);
  auto short_file = store->ReadPayload("truncated");
  ASSERT_FALSE(short_file);
  EXPECT_NE(short_file.error().message.find("200 bytes, the catalog says 300"), std::string::npos)
      << short_file.error().message;
  auto missing = store->ReadPayload("gone");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find(gone), std::string::npos);
  EXPECT_NE(missing.error().message.find("missing"), std::string::npos);

  auto check = store->Check();
  ASSERT_TRUE(check);
  EXPECT_EQ(check->integrity, "ok") << "the catalog itself is fine";
  EXPECT_FALSE(check->ok());
  ASSERT_EQ(check->bad_payloads.size(), 3u);
  EXPECT_EQ(check->bad_payloads[0].id, "flipped");
  EXPECT_EQ(check->bad_payloads[0].file, flipped);
  EXPECT_EQ(check->bad_payloads[1].id, "truncated");
  EXPECT_EQ(check->bad_payloads[2].id, "gone");
}

TEST_F(ProductStoreTest, UnknownIdsAreErrors) {
  auto store = ProductStore::Open(store_dir());
  ASSERT_TRUE(store) << store.error().message;
  auto got = store->Get("nope");
  ASSERT_FALSE(got);
  EXPECT_NE(got.error().message.find("\"nope\": not in the store"), std::string::npos);
  EXPECT_FALSE(store->ReadPayload("nope"));
  EXPECT_FALSE(store->SetValue("nope", 1));
}

TEST_F(ProductStoreTest, OpenRejectsAFileNamingThePath) {
  fs::create_directories(dir_);
  const std::string file = (dir_ / "store").string();
  std::ofstream(file) << "not a folder";
  auto store = ProductStore::Open(file);
  ASSERT_FALSE(store);
  EXPECT_NE(store.error().message.find(file + ": expected a product store folder, got a file"),
            std::string::npos)
      << store.error().message;
}

TEST_F(ProductStoreTest, OpenRejectsACatalogThatIsNotAnSqliteDatabase) {
  fs::create_directories(store_dir());
  const std::string catalog = (fs::path(store_dir()) / "catalog.sqlite").string();
  std::ofstream(catalog) << "this is a text file pretending to be a catalog, long enough to "
                            "have a header that SQLite reads and rejects...............";
  auto store = ProductStore::Open(store_dir());
  ASSERT_FALSE(store);
  EXPECT_NE(store.error().message.find(catalog), std::string::npos) << store.error().message;
  EXPECT_NE(store.error().message.find("not a product store catalog"), std::string::npos);
}

TEST_F(ProductStoreTest, OpenRejectsAnSqliteDatabaseFromSomethingElse) {
  fs::create_directories(store_dir());
  const std::string catalog = (fs::path(store_dir()) / "catalog.sqlite").string();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(catalog.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE photos(name TEXT)", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  auto store = ProductStore::Open(store_dir());
  ASSERT_FALSE(store);
  EXPECT_NE(store.error().message.find(catalog + ": not a product store catalog"),
            std::string::npos)
      << store.error().message;

  // A catalog with our meta table but another format is named by field.
  fs::remove_all(store_dir());
  fs::create_directories(store_dir());
  ASSERT_EQ(sqlite3_open(catalog.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT);"
                         "INSERT INTO meta VALUES ('format', 'someone-elses-store');",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  store = ProductStore::Open(store_dir());
  ASSERT_FALSE(store);
  EXPECT_NE(store.error().message.find(catalog + ": meta.format: expected"), std::string::npos)
      << store.error().message;
}

TEST_F(ProductStoreTest, OpenRefusesToTurnAFolderOfOtherThingsIntoAStore) {
  fs::create_directories(store_dir());
  std::ofstream(fs::path(store_dir()) / "poses.csv") << "filename,lat\n";
  auto store = ProductStore::Open(store_dir());
  ASSERT_FALSE(store);
  EXPECT_NE(store.error().message.find(store_dir() + ": not a product store"), std::string::npos)
      << store.error().message;
  EXPECT_FALSE(fs::exists(fs::path(store_dir()) / "catalog.sqlite"));
}

TEST_F(ProductStoreTest, OpenWithoutCreateRejectsAMissingStore) {
  ProductStoreOptions options;
  options.create_if_missing = false;
  auto store = ProductStore::Open(store_dir(), options);
  ASSERT_FALSE(store);
  EXPECT_NE(store.error().message.find(store_dir() + ": no product store there"), std::string::npos)
      << store.error().message;
  EXPECT_FALSE(fs::exists(store_dir())) << "nothing was made";
  fs::create_directories(store_dir());
  store = ProductStore::Open(store_dir(), options);
  ASSERT_FALSE(store);
  EXPECT_NE(store.error().message.find("no catalog.sqlite"), std::string::npos);
}

// Runs SQL on a store's catalog behind its back (what another tool, or a killed Put, leaves).
void ExecOnCatalog(const std::string& store_dir, const char* sql) {
  const std::string catalog = (fs::path(store_dir) / "catalog.sqlite").string();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(catalog.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, &error), SQLITE_OK) << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST_F(ProductStoreTest, OpenRemovesOnlyWhatAnInterruptedPutLeftAndQuarantinesOtherFiles) {
  {
    auto store = ProductStore::Open(store_dir());
    ASSERT_TRUE(store) << store.error().message;
    ASSERT_TRUE(store->Put(MakeProduct("kept", 1, 0), "payload"));
  }
  // A Put killed between its rename and its commit: its name is pending in the catalog.
  const fs::path payloads = fs::path(store_dir()) / "payloads";
  ExecOnCatalog(store_dir(),
                "INSERT INTO pending_payloads(name) VALUES ('lost-0123456789abcdef.bin'), "
                "('never-written-0123456789abcdef.bin')");
  std::ofstream(payloads / "lost-0123456789abcdef.bin") << "never committed";
  std::ofstream(payloads / "lost-0123456789abcdef.bin.tmp") << "half written";
  // Files the catalog does not list and no Put of this store was writing: somebody's data.
  std::ofstream(payloads / "unlisted-fedcba9876543210.bin") << "a product of another catalog";
  std::ofstream(payloads / "notes.txt") << "an operator's notes";

  const fs::path quarantine = fs::path(store_dir()) / "quarantine";
  {
    auto first = ProductStore::Open(store_dir());
    ASSERT_TRUE(first) << first.error().message;
    EXPECT_EQ(first->interrupted_puts_cleaned(), 2);
    EXPECT_FALSE(fs::exists(payloads / "lost-0123456789abcdef.bin"));
    EXPECT_FALSE(fs::exists(payloads / "lost-0123456789abcdef.bin.tmp"));
    ASSERT_EQ(first->quarantined().size(), 2u);
    EXPECT_EQ(first->quarantined()[0].from, (payloads / "notes.txt").string());
    EXPECT_EQ(first->quarantined()[0].to, (quarantine / "notes.txt").string());
    EXPECT_EQ(first->quarantined()[1].to, (quarantine / "unlisted-fedcba9876543210.bin").string());
    EXPECT_EQ(ReadAll(quarantine / "notes.txt"), "an operator's notes");
    EXPECT_EQ(ReadAll(quarantine / "unlisted-fedcba9876543210.bin"),
              "a product of another catalog");
    EXPECT_EQ(AsString(first->ReadPayload("kept").value()), "payload");
    auto check = first->Check();
    ASSERT_TRUE(check);
    EXPECT_TRUE(check->orphan_files.empty());
    EXPECT_EQ(check->quarantined_files.size(), 2u);
  }

  // A second file of the same name is quarantined beside the first, never over it.
  std::ofstream(payloads / "notes.txt") << "newer notes";
  auto again = ProductStore::Open(store_dir());
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_EQ(again->interrupted_puts_cleaned(), 0) << "the pending names went with their files";
  ASSERT_EQ(again->quarantined().size(), 1u);
  EXPECT_EQ(again->quarantined()[0].to, (quarantine / "notes.txt.1").string());
  EXPECT_EQ(ReadAll(quarantine / "notes.txt"), "an operator's notes");
  EXPECT_EQ(ReadAll(quarantine / "notes.txt.1"), "newer notes");
}

TEST_F(ProductStoreTest, OpenLeavesThePayloadFolderAloneWhileAnotherProcessHasTheStoreOpen) {
  auto first = ProductStore::Open(store_dir());
  ASSERT_TRUE(first) << first.error().message;
  // A writer may be between its rename and its commit: a second Open touches nothing.
  const fs::path payloads = fs::path(store_dir()) / "payloads";
  ExecOnCatalog(store_dir(),
                "INSERT INTO pending_payloads(name) VALUES ('in-flight-0123456789abcdef.bin')");
  std::ofstream(payloads / "in-flight-0123456789abcdef.bin") << "about to be committed";
  auto second = ProductStore::Open(store_dir());
  ASSERT_TRUE(second) << second.error().message;
  EXPECT_EQ(second->interrupted_puts_cleaned(), 0);
  EXPECT_TRUE(second->quarantined().empty());
  EXPECT_TRUE(fs::exists(payloads / "in-flight-0123456789abcdef.bin"));
  EXPECT_EQ(second->Check()->orphan_files.size(), 1u);
}

TEST_F(ProductStoreTest, AZeroByteCatalogIsAnErrorNamingItAndNothingIsDeleted) {
  std::string store_id;
  {
    auto store = ProductStore::Open(store_dir());
    ASSERT_TRUE(store) << store.error().message;
    store_id = store->store_id();
    ASSERT_TRUE(store->Put(MakeProduct("a", 1, 0), "payload a"));
    ASSERT_TRUE(store->Put(MakeProduct("b", 1, 0), "payload b"));
  }
  const fs::path catalog = fs::path(store_dir()) / "catalog.sqlite";
  for (const char* suffix : {"-wal", "-shm"}) fs::remove(fs::path(catalog).concat(suffix));
  fs::resize_file(catalog, 0);
  const fs::path payloads = fs::path(store_dir()) / "payloads";
  auto files = [&] {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(payloads)) names.push_back(e.path().string());
    std::sort(names.begin(), names.end());
    return names;
  };
  const std::vector<std::string> before = files();
  ASSERT_EQ(before.size(), 2u);
  for (const bool create : {true, false}) {
    ProductStoreOptions options;
    options.create_if_missing = create;
    auto store = ProductStore::Open(store_dir(), options);
    ASSERT_FALSE(store) << "a new store " << store->store_id() << " over store " << store_id;
    EXPECT_NE(store.error().message.find(catalog.string() + ": the catalog is empty (0 bytes)"),
              std::string::npos)
        << store.error().message;
    EXPECT_EQ(files(), before) << "every payload is still there";
    EXPECT_EQ(fs::file_size(catalog), 0u) << "the catalog was not rewritten";
    EXPECT_FALSE(fs::exists(fs::path(store_dir()) / "quarantine"));
  }
}

TEST_F(ProductStoreTest, ACatalogWithNoTablesIsAnErrorNotANewStore) {
  fs::create_directories(store_dir());
  // A valid SQLite file with no tables (what an earlier version made of a zero-byte catalog).
  ExecOnCatalog(store_dir(), "PRAGMA user_version = 7");
  const std::string catalog = (fs::path(store_dir()) / "catalog.sqlite").string();
  ASSERT_GT(fs::file_size(catalog), 0u);
  auto store = ProductStore::Open(store_dir());
  ASSERT_FALSE(store);
  EXPECT_NE(store.error().message.find(catalog + ": not a product store catalog: it has no tables"),
            std::string::npos)
      << store.error().message;
}

TEST_F(ProductStoreTest, AStoreWhoseFirstOpenWasKilledWhileMakingTheCatalogOpensAsNew) {
  // What a first Open killed before its rename leaves: the lock and a half-built catalog.
  fs::create_directories(store_dir());
  std::ofstream(fs::path(store_dir()) / "store.lock");
  std::ofstream(fs::path(store_dir()) / "catalog.sqlite.new") << "half a database";
  std::ofstream(fs::path(store_dir()) / "catalog.sqlite.new-journal") << "its journal";
  auto store = ProductStore::Open(store_dir());
  ASSERT_TRUE(store) << store.error().message;
  ASSERT_TRUE(store->Put(MakeProduct("a", 1, 0), "payload"));
  EXPECT_FALSE(fs::exists(fs::path(store_dir()) / "catalog.sqlite.new"));
  EXPECT_EQ(store->Check()->integrity, "ok");
}

TEST_F(ProductStoreTest, ValueUpdatesAreOneTransaction) {
  auto store = ProductStore::Open(store_dir());
  ASSERT_TRUE(store) << store.error().message;
  ASSERT_TRUE(store->Put(MakeProduct("a", 1, 0), "a"));
  ASSERT_TRUE(store->Put(MakeProduct("b", 2, 0), "b"));
  const std::vector<ValueUpdate> bad = {{"a", 7}, {"missing", 3}};
  auto s = store->SetValues(bad);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("\"missing\""), std::string::npos) << s.error().message;
  EXPECT_EQ(store->Get("a")->product.value, 1) << "nothing of a rejected update is applied";
  EXPECT_FALSE(store->SetValue("a", -2));
  const std::vector<ValueUpdate> good = {{"a", 7}, {"b", 0.5}};
  ASSERT_TRUE(store->SetValues(good));
  EXPECT_EQ(store->Get("a")->product.value, 7);
  EXPECT_EQ(store->Get("b")->product.value, 0.5);
}

// Storage full: a product that would go past the capacity is refused, naming it;
// what the store holds is untouched and still reads back and downlinks.
TEST_F(ProductStoreTest, AFullStoreRefusesANewProductNamingItAndKeepsEverythingItHolds) {
  ProductStoreOptions options;
  options.capacity_bytes = 1000;
  auto store = ProductStore::Open(store_dir(), options);
  ASSERT_TRUE(store) << store.error().message;
  const std::string first = MakePayload(600, 1), second = MakePayload(400, 2);
  ASSERT_TRUE(store->Put(MakeProduct("img-1", 5, 10), first));
  auto refused = store->Put(MakeProduct("img-2", 5, 20), MakePayload(401, 3));
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("store full"), std::string::npos)
      << refused.error().message;
  EXPECT_NE(refused.error().message.find("\"img-2\""), std::string::npos);
  EXPECT_NE(refused.error().message.find("600 of its capacity of 1000 bytes"), std::string::npos)
      << refused.error().message;
  EXPECT_FALSE(store->Fits(401).value());
  EXPECT_TRUE(store->Fits(400).value());
  ASSERT_TRUE(store->Put(MakeProduct("img-3", 5, 30), second)) << "exactly full still fits";
  EXPECT_EQ(store->StoredBytes().value(), 1000u);
  EXPECT_FALSE(store->Put(MakeProduct("tiny", 5, 40), "x"));
  EXPECT_EQ(store->Count().value(), 2);
  EXPECT_EQ(AsString(store->ReadPayload("img-1").value()), first);
  EXPECT_EQ(AsString(store->ReadPayload("img-3").value()), second);
  const auto check = store->Check();
  ASSERT_TRUE(check);
  EXPECT_TRUE(check->ok());
  EXPECT_TRUE(check->orphan_files.empty()) << "nothing written for a refused Put";
}

TEST_F(ProductStoreTest, ABatchThatDoesNotFitIsRefusedWhole) {
  ProductStoreOptions options;
  options.capacity_bytes = 10;
  auto store = ProductStore::Open(store_dir(), options);
  ASSERT_TRUE(store) << store.error().message;
  const std::string a = "aaaaaa", b = "bbbbbb";
  auto span = [](const std::string& s) {
    return std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
  };
  const std::vector<ProductToPut> batch = {{MakeProduct("a", 1, 1), span(a)},
                                           {MakeProduct("b", 1, 2), span(b)}};
  auto refused = store->PutBatch(batch);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("a batch of 2 products"), std::string::npos)
      << refused.error().message;
  EXPECT_EQ(store->Count().value(), 0);
  EXPECT_TRUE(store->Check()->orphan_files.empty());
}

TEST_F(ProductStoreTest, ACapacityCutBelowWhatIsHeldRemovesNothingAndTheQueueStillDownlinks) {
  auto store = ProductStore::Open(store_dir());
  ASSERT_TRUE(store) << store.error().message;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(store->Put(MakeProduct("img-" + std::to_string(i), i, i), MakePayload(100, i)));
  }
  EXPECT_FALSE(store->capacity_bytes());
  // A memory bank fails: the capacity becomes less than what is held.
  ASSERT_TRUE(store->SetCapacityBytes(250));
  EXPECT_EQ(store->capacity_bytes(), 250u);
  auto refused = store->Put(MakeProduct("img-new", 9, 9), "x");
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("store full"), std::string::npos);
  EXPECT_EQ(store->Count().value(), 4);
  EXPECT_EQ(store->StoredBytes().value(), 400u);
  // The downlink goes on over what is held, and its ack is recorded.
  auto pass = store->PlanPass(250);
  ASSERT_TRUE(pass) << pass.error().message;
  EXPECT_EQ(pass->selected.size(), 2u);
  auto acked = store->Acknowledge({"test ground", *pass});
  ASSERT_TRUE(acked) << acked.error().message;
  EXPECT_EQ(store->UnsentCount().value(), 2);
  for (int i = 0; i < 4; ++i) {
    const auto payload = store->ReadPayload("img-" + std::to_string(i));
    ASSERT_TRUE(payload) << payload.error().message;
    EXPECT_EQ(AsString(*payload), MakePayload(100, i));
  }
  EXPECT_TRUE(store->Check()->ok());
  EXPECT_FALSE(store->SetCapacityBytes(0)) << "a capacity of 0 bytes is not a store";
  ASSERT_TRUE(store->SetCapacityBytes(std::nullopt));
  EXPECT_TRUE(store->Put(MakeProduct("img-new", 9, 9), "x"));
}

}  // namespace
}  // namespace aeroasis
