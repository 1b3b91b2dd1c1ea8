// `aeroasis downlink` and `aeroasis downlink ack` as a user runs them, on a store the test makes
// with the data library.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aeroasis/data/product_store.hpp"
#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

using testing::CliRun;
using testing::RunCli;

class DownlinkCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = (dir_ / "store").string();
    manifest_ = (dir_ / "manifest.json").string();
  }

  // A store of products "p0".."p<n-1>", value n - i (p0 first), `bytes` bytes each, filled with
  // letters from `first_letter` on.
  void MakeStore(int n, std::size_t bytes, char first_letter = 'a') {
    MakeStoreIn(store_, n, bytes, first_letter);
  }
  void MakeStoreIn(const std::string& dir, int n, std::size_t bytes, char first_letter) {
    auto store = ProductStore::Open(dir);
    ASSERT_TRUE(store) << store.error().message;
    for (int i = 0; i < n; ++i) {
      DataProduct p;
      p.id = "p";
      p.id += std::to_string(i);  // (not operator+: GCC 12's -Wrestrict false positive)
      p.kind = i % 2 ? ProductKind::kThumbnail : ProductKind::kSummary;
      p.value = n - i;
      p.created_s = i;
      ASSERT_TRUE(store->Put(p, std::string(bytes, static_cast<char>(first_letter + i % 26))));
    }
  }
  nlohmann::json ReadJson(const std::string& path) {
    std::ifstream in(path);
    return nlohmann::json::parse(in);
  }
  std::vector<std::string> SelectedIds(const nlohmann::json& manifest) {
    std::vector<std::string> ids;
    for (const auto& item : manifest.at("selected")) ids.push_back(item.at("id"));
    return ids;
  }
  std::string Downlink(std::uint64_t budget) {
    return "downlink --store " + store_ + " --budget " + std::to_string(budget) + " --out " +
           manifest_;
  }

  testing::UniqueTempDir temp_{"downlink_cli"};
  fs::path dir_ = temp_.path();
  std::string store_;
  std::string manifest_;
};

TEST_F(DownlinkCliTest, WritesTheManifestInSendOrderWithinTheBudget) {
  MakeStore(10, 100);
  const CliRun r = RunCli(Downlink(450));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(manifest_), std::string::npos) << "says where the manifest is";
  const nlohmann::json m = ReadJson(manifest_);
  EXPECT_EQ(m.at("budget_bytes"), 450);
  EXPECT_EQ(m.at("total_bytes"), 400);
  EXPECT_EQ(m.at("deferred_count"), 6);
  EXPECT_EQ(m.at("pass"), 1);
  EXPECT_EQ(SelectedIds(m), (std::vector<std::string>{"p0", "p1", "p2", "p3"}));
  const auto& first = m.at("selected").at(0);
  EXPECT_EQ(first.at("kind"), "summary");
  EXPECT_EQ(first.at("bytes"), 100);
  EXPECT_EQ(first.at("value"), 10.0);
  EXPECT_EQ(m.at("selected").at(1).at("kind"), "thumbnail");
  EXPECT_TRUE(m.at("skipped_corrupt").empty());
}

TEST_F(DownlinkCliTest, AckMarksTheProductsSentAndTheNextPassGoesOn) {
  MakeStore(6, 100);
  ASSERT_EQ(RunCli(Downlink(300)).exit_code, 0);
  EXPECT_EQ(SelectedIds(ReadJson(manifest_)), (std::vector<std::string>{"p0", "p1", "p2"}));
  const CliRun ack = RunCli("downlink ack --store " + store_ + " --manifest " + manifest_);
  ASSERT_EQ(ack.exit_code, 0) << ack.output;
  EXPECT_NE(ack.output.find("3 products marked sent"), std::string::npos) << ack.output;
  ASSERT_EQ(RunCli(Downlink(1000)).exit_code, 0);
  const nlohmann::json second = ReadJson(manifest_);
  EXPECT_EQ(SelectedIds(second), (std::vector<std::string>{"p3", "p4", "p5"}));
  EXPECT_EQ(second.at("pass"), 2);
  auto store = ProductStore::Open(store_);
  ASSERT_TRUE(store) << store.error().message;
  EXPECT_EQ(store->Get("p0")->sent_in_pass, 1);
  EXPECT_EQ(store->Get("p3")->sent_in_pass, 0) << "not acknowledged yet";
}

TEST_F(DownlinkCliTest, ReportsACorruptPayloadAndStillWritesTheManifest) {
  MakeStore(3, 100);
  std::string rotten;
  {
    auto store = ProductStore::Open(store_);
    ASSERT_TRUE(store);
    rotten = store->Get("p1")->payload_file;
  }
  std::ofstream(rotten, std::ios::binary | std::ios::trunc) << std::string(100, '#');
  const CliRun r = RunCli(Downlink(1000));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(rotten), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("\"p1\""), std::string::npos) << r.output;
  const nlohmann::json m = ReadJson(manifest_);
  EXPECT_EQ(SelectedIds(m), (std::vector<std::string>{"p0", "p2"}));
  ASSERT_EQ(m.at("skipped_corrupt").size(), 1u);
  EXPECT_EQ(m.at("skipped_corrupt").at(0).at("id"), "p1");
  EXPECT_EQ(m.at("skipped_corrupt").at(0).at("file"), rotten);
}

TEST_F(DownlinkCliTest, RefusesAMissingStoreAndMakesNone) {
  const CliRun r = RunCli(Downlink(1000));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(store_ + ": no product store there"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(store_));
  EXPECT_FALSE(fs::exists(manifest_));
  const CliRun ack = RunCli("downlink ack --store " + store_ + " --manifest " + manifest_);
  EXPECT_EQ(ack.exit_code, 2);
}

TEST_F(DownlinkCliTest, RefusesANegativeOrMalformedBudget) {
  MakeStore(1, 10);
  for (const std::string budget : {"-5", "--budget=-5", "12kB", "1e6"}) {
    const std::string args =
        budget.rfind("--", 0) == 0
            ? "downlink --store " + store_ + " " + budget + " --out " + manifest_
            : "downlink --store " + store_ + " --budget " + budget + " --out " + manifest_;
    const CliRun r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << budget << ": " << r.output;
    EXPECT_NE(r.output.find("--budget: expected a whole number in [0, "), std::string::npos)
        << budget << ": " << r.output;
  }
  EXPECT_FALSE(fs::exists(manifest_));
}

TEST_F(DownlinkCliTest, AckRefusesAMalformedManifestNamingFileAndField) {
  MakeStore(2, 10);
  ASSERT_EQ(RunCli(Downlink(1000)).exit_code, 0);
  nlohmann::json m = ReadJson(manifest_);
  const auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  };
  struct Case {
    std::string name, text, expected;
  };
  nlohmann::json unknown_id = m;
  unknown_id["selected"][1]["id"] = "p77";
  nlohmann::json no_id = m;
  no_id["selected"][0].erase("id");
  nlohmann::json other_store = m;
  other_store["store_id"] = "ffffffffffffffffffffffffffffffff";
  const std::vector<Case> cases = {
      {"broken.json", "{\"store_id\": ", "broken.json: not valid JSON"},
      {"no_id.json", no_id.dump(), "no_id.json: selected[0].id: missing"},
      {"unknown.json", unknown_id.dump(), "unknown.json: selected[1].id: no product \"p77\""},
      {"other.json", other_store.dump(), "other.json: store_id: expected"},
  };
  for (const auto& c : cases) {
    const CliRun r =
        RunCli("downlink ack --store " + store_ + " --manifest " + write(c.name, c.text));
    EXPECT_EQ(r.exit_code, 2) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.name << ": " << r.output;
  }
  auto store = ProductStore::Open(store_);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->UnsentCount().value(), 2) << "a refused ack marks nothing";
}

std::int64_t UnsentIn(const std::string& dir) {
  auto store = ProductStore::Open(dir);
  EXPECT_TRUE(store) << store.error().message;
  return store ? store->UnsentCount().value() : -1;
}

TEST_F(DownlinkCliTest, AckRefusesAManifestWithEditedBytesCrcOrKindNamingProductAndField) {
  MakeStore(3, 100);
  ASSERT_EQ(RunCli(Downlink(1000)).exit_code, 0);
  const nlohmann::json m = ReadJson(manifest_);
  ASSERT_EQ(m.at("selected").at(1).at("id"), "p1");
  struct Case {
    std::string field;
    nlohmann::json value;
  };
  const std::vector<Case> cases = {
      {"bytes", 99}, {"crc32", "00000000"}, {"kind", "image"}, {"created_s", 5}, {"value", 9}};
  for (const auto& c : cases) {
    nlohmann::json edited = m;
    edited["selected"][1][c.field] = c.value;
    const std::string path = (dir_ / ("edited-" + c.field + ".json")).string();
    std::ofstream(path) << edited.dump(2);
    const CliRun r = RunCli("downlink ack --store " + store_ + " --manifest " + path);
    EXPECT_EQ(r.exit_code, 2) << c.field << ": " << r.output;
    EXPECT_NE(r.output.find(path + ": selected[1] (product \"p1\")." + c.field + ": expected"),
              std::string::npos)
        << c.field << ": " << r.output;
    EXPECT_EQ(UnsentIn(store_), 3) << c.field << ": nothing is marked sent, p0 included";
  }
  // The manifest as written is still accepted.
  const CliRun ok = RunCli("downlink ack --store " + store_ + " --manifest " + manifest_);
  ASSERT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_EQ(UnsentIn(store_), 0);
}

TEST_F(DownlinkCliTest, AckRefusesAnotherStoresManifestWithItsStoreIdEdited) {
  MakeStore(2, 100);
  ASSERT_EQ(RunCli(Downlink(1000)).exit_code, 0);  // our pass 1
  const std::string our_id = ReadJson(manifest_).at("store_id");
  // Another store with the same ids and sizes but other contents, and its own pass 1.
  const std::string other = (dir_ / "other-store").string();
  MakeStoreIn(other, 2, 100, 'k');
  const std::string theirs = (dir_ / "theirs.json").string();
  ASSERT_EQ(RunCli("downlink --store " + other + " --budget 1000 --out " + theirs).exit_code, 0);
  nlohmann::json edited = ReadJson(theirs);
  ASSERT_NE(edited.at("store_id"), our_id);
  edited["store_id"] = our_id;
  std::ofstream(theirs) << edited.dump(2);
  const CliRun r = RunCli("downlink ack --store " + store_ + " --manifest " + theirs);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(theirs + ": selected[0] (product \"p0\").crc32: expected"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(UnsentIn(store_), 2) << "nothing is marked sent";
}

TEST_F(DownlinkCliTest, AZeroByteCatalogIsRefusedNamingItAndNoPayloadIsLost) {
  MakeStore(3, 100);
  ASSERT_EQ(RunCli(Downlink(1000)).exit_code, 0);
  const nlohmann::json first = ReadJson(manifest_);
  const fs::path catalog = fs::path(store_) / "catalog.sqlite";
  for (const char* suffix : {"-wal", "-shm"}) fs::remove(fs::path(catalog).concat(suffix));
  fs::resize_file(catalog, 0);
  const auto payload_count = [&] {
    return std::distance(fs::directory_iterator(fs::path(store_) / "payloads"),
                         fs::directory_iterator());
  };
  ASSERT_EQ(payload_count(), 3);
  const std::string refused_at = catalog.string() + ": the catalog is empty (0 bytes)";
  const CliRun r = RunCli(Downlink(1000));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(refused_at), std::string::npos) << r.output;
  EXPECT_EQ(ReadJson(manifest_), first) << "the manifest was not rewritten";
  const CliRun ack = RunCli("downlink ack --store " + store_ + " --manifest " + manifest_);
  EXPECT_EQ(ack.exit_code, 2) << ack.output;
  EXPECT_NE(ack.output.find(refused_at), std::string::npos) << ack.output;
  EXPECT_EQ(payload_count(), 3) << "every payload is still there";
  EXPECT_EQ(fs::file_size(catalog), 0u) << "no new catalog was made over it";
}

TEST_F(DownlinkCliTest, AnUnlistedPayloadFileIsQuarantinedAndNamedNeverRemoved) {
  MakeStore(2, 100);
  const fs::path stray = fs::path(store_) / "payloads" / "p9-00000000deadbeef.bin";
  std::ofstream(stray) << "a payload the catalog does not list";
  const CliRun r = RunCli(Downlink(1000));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path moved = fs::path(store_) / "quarantine" / "p9-00000000deadbeef.bin";
  EXPECT_NE(r.output.find(stray.string() + ": not in the catalog; moved to " + moved.string()),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(stray));
  std::ifstream in(moved);
  std::string text;
  std::getline(in, text);
  EXPECT_EQ(text, "a payload the catalog does not list");
  EXPECT_EQ(SelectedIds(ReadJson(manifest_)), (std::vector<std::string>{"p0", "p1"}));
}

}  // namespace
}  // namespace aeroasis
