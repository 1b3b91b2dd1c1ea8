// The downlink queue and passes: order, the budget rule, acknowledgement, re-prioritization,
// corrupt payloads, and the manifest's JSON form.
#include "aeroasis/data/downlink.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "aeroasis/data/product_store.hpp"
#include "data/store_test_util.hpp"

namespace aeroasis {
namespace {

using testing::FlipByte;
using testing::MakePayload;
using testing::MakeProduct;

// "p<i>" (built with += rather than operator+, which trips GCC 12's -Wrestrict false positive).
std::string Pid(int i) {
  std::string id = "p";
  id += std::to_string(i);
  return id;
}

class DownlinkTest : public testing::StoreTest {
 protected:
  void SetUp() override {
    StoreTest::SetUp();
    auto store = ProductStore::Open(store_dir());
    ASSERT_TRUE(store) << store.error().message;
    store_.emplace(std::move(*store));
  }
  void TearDown() override {
    store_.reset();
    StoreTest::TearDown();
  }
  void Put(const std::string& id, double value, double created_s, std::size_t bytes) {
    auto s = store_->Put(MakeProduct(id, value, created_s), MakePayload(bytes));
    ASSERT_TRUE(s) << s.error().message;
  }
  std::vector<std::string> QueueIds() {
    std::vector<std::string> ids;
    auto queue = store_->Queue();
    EXPECT_TRUE(queue) << queue.error().message;
    for (const auto& p : *queue) ids.push_back(p.product.id);
    return ids;
  }
  static std::vector<std::string> Ids(const DownlinkPass& pass) {
    std::vector<std::string> ids;
    for (const auto& item : pass.selected) ids.push_back(item.id);
    return ids;
  }
  DownlinkAck AckOf(const DownlinkPass& pass) {
    auto ack = ParseManifest(ManifestToJson(pass), "manifest.json");
    EXPECT_TRUE(ack) << ack.error().message;
    return *ack;
  }
  // A manifest item with what the store holds for `id` (as a pass would list it).
  ManifestItem ItemOf(const std::string& id) {
    const StoredProduct s = store_->Get(id).value();
    return {s.product.id,    s.product.kind,      s.product.bytes,
            s.product.value, s.product.created_s, s.crc32};
  }
  std::optional<ProductStore> store_;
};

TEST_F(DownlinkTest, QueueOrdersByValueThenOldestFirstThenId) {
  Put("low", 1, 0, 10);
  Put("tie-new", 5, 200, 10);
  Put("high", 9, 300, 10);
  Put("tie-old", 5, 100, 10);
  Put("tie-old-b", 5, 100, 10);
  Put("tie-old-a", 5, 100, 10);
  EXPECT_EQ(QueueIds(), (std::vector<std::string>{"high", "tie-old", "tie-old-a", "tie-old-b",
                                                  "tie-new", "low"}));
  EXPECT_EQ(store_->Queue(2)->size(), 2u);
}

TEST_F(DownlinkTest, ATooBigProductIsDeferredAndSmallerLaterOnesStillGo) {
  Put("a", 9, 0, 600);
  Put("b", 8, 0, 500);  // does not fit after a
  Put("c", 7, 0, 300);
  Put("d", 6, 0, 200);  // does not fit after c
  Put("e", 5, 0, 100);
  Put("huge", 4, 0, 5000);
  auto pass = store_->PlanPass(1000);
  ASSERT_TRUE(pass) << pass.error().message;
  EXPECT_EQ(Ids(*pass), (std::vector<std::string>{"a", "c", "e"}));
  EXPECT_EQ(pass->total_bytes, 1000u);
  EXPECT_EQ(pass->budget_bytes, 1000u);
  EXPECT_EQ(pass->deferred_count, 3);
  EXPECT_EQ(pass->oversize_count, 1) << "huge never fits a 1000-byte pass";
  EXPECT_EQ(pass->pass, 1);
  EXPECT_EQ(pass->store_id, store_->store_id());
  EXPECT_EQ(pass->selected[0].bytes, 600u);
  EXPECT_EQ(pass->selected[0].value, 9);
  EXPECT_EQ(pass->selected[0].crc32, store_->Get("a")->crc32);

  auto empty = store_->PlanPass(0);
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->selected.empty());
  EXPECT_EQ(empty->deferred_count, 6);
  EXPECT_EQ(empty->pass, 2) << "pass numbers go up";
}

// Property check over seeded random stores and budgets: the manifest never exceeds the budget,
// lists products in queue order, and defers a product only when it did not fit what was left.
TEST_F(DownlinkTest, ManifestNeverExceedsTheBudgetAndFollowsTheQueueOrder) {
  Rng rng(17);
  for (int i = 0; i < 60; ++i) {
    // Few distinct values and times, so ties are common.
    Put(Pid(i), rng.UniformInt(0, 5), rng.UniformInt(0, 3),
        static_cast<std::size_t>(rng.UniformInt(1, 400)));
  }
  const auto queue = store_->Queue().value();
  for (int trial = 0; trial < 25; ++trial) {
    const auto budget = static_cast<std::uint64_t>(rng.UniformInt(0, 12000));
    auto pass = store_->PlanPass(budget);
    ASSERT_TRUE(pass) << pass.error().message;
    EXPECT_LE(pass->total_bytes, budget);
    std::uint64_t sum = 0;
    for (const auto& item : pass->selected) sum += item.bytes;
    EXPECT_EQ(sum, pass->total_bytes);
    // Walk the queue as the rule says and compare.
    std::vector<std::string> expected;
    std::uint64_t left = budget;
    for (const auto& p : queue) {
      if (p.product.bytes <= left) {
        expected.push_back(p.product.id);
        left -= p.product.bytes;
      }
    }
    EXPECT_EQ(Ids(*pass), expected) << "budget " << budget;
    EXPECT_EQ(pass->deferred_count,
              static_cast<std::int64_t>(queue.size() - pass->selected.size()));
  }
}

TEST_F(DownlinkTest, AckThenASecondPassNeverResends) {
  for (int i = 0; i < 20; ++i) Put(Pid(i), 20 - i, i, 100);
  std::set<std::string> sent;
  for (int round = 0; round < 6; ++round) {
    auto pass = store_->PlanPass(450);  // four per pass
    ASSERT_TRUE(pass) << pass.error().message;
    for (const auto& id : Ids(*pass)) {
      EXPECT_FALSE(sent.count(id)) << id << " sent twice (pass " << pass->pass << ")";
    }
    auto report = store_->Acknowledge(AckOf(*pass));
    ASSERT_TRUE(report) << report.error().message;
    EXPECT_EQ(report->marked_sent, static_cast<std::int64_t>(pass->selected.size()));
    for (const auto& id : Ids(*pass)) sent.insert(id);
  }
  EXPECT_EQ(sent.size(), 20u);
  EXPECT_EQ(store_->UnsentCount().value(), 0);
  EXPECT_EQ(store_->Get("p0")->sent_in_pass, 1);
  EXPECT_EQ(store_->Get("p19")->sent_in_pass, 5);

  // Still true after a restart.
  store_.reset();
  auto reopened = ProductStore::Open(store_dir());
  ASSERT_TRUE(reopened) << reopened.error().message;
  EXPECT_TRUE(reopened->PlanPass(1'000'000)->selected.empty());
}

TEST_F(DownlinkTest, WithoutAnAckTheNextPassResendsAndARepeatedAckIsHarmless) {
  Put("a", 2, 0, 100);
  Put("b", 1, 0, 100);
  auto first = store_->PlanPass(1000).value();
  auto second = store_->PlanPass(1000).value();
  EXPECT_EQ(Ids(first), Ids(second)) << "an unacknowledged pass may have been lost: resend";
  ASSERT_TRUE(store_->Acknowledge(AckOf(second)));
  auto repeat = store_->Acknowledge(AckOf(second));
  ASSERT_TRUE(repeat) << repeat.error().message;
  EXPECT_EQ(repeat->marked_sent, 0);
  EXPECT_EQ(repeat->already_sent, 2);
  // The late ack of the first pass, for products the second already covered, is harmless too.
  auto late = store_->Acknowledge(AckOf(first));
  ASSERT_TRUE(late) << late.error().message;
  EXPECT_EQ(late->already_sent, 2);
  EXPECT_EQ(store_->Get("a")->sent_in_pass, second.pass);
}

TEST_F(DownlinkTest, ThePartOfAManifestTheGroundReceivedCanBeAcknowledgedAlone) {
  Put("a", 3, 0, 100);
  Put("b", 2, 0, 100);
  Put("c", 1, 0, 100);
  auto pass = store_->PlanPass(1000).value();
  DownlinkAck ack = AckOf(pass);
  ASSERT_EQ(ack.manifest.selected.size(), 3u);
  ack.manifest.selected = {ack.manifest.selected[1]};  // only b arrived
  ASSERT_TRUE(store_->Acknowledge(ack));
  EXPECT_EQ(Ids(store_->PlanPass(1000).value()), (std::vector<std::string>{"a", "c"}));
}

TEST_F(DownlinkTest, RePrioritizationChangesTheOrder) {
  Put("dune-1", 5, 0, 100);
  Put("dune-10", 5, 10, 100);
  Put("crater", 4, 5, 100);
  EXPECT_EQ(QueueIds(), (std::vector<std::string>{"dune-1", "dune-10", "crater"}));
  EXPECT_EQ(Ids(store_->PlanPass(250).value()), (std::vector<std::string>{"dune-1", "dune-10"}));
  // Analysis finds the tenth image of the dune field redundant and the crater novel.
  const std::vector<ValueUpdate> updates = {{"dune-10", 0.5}, {"crater", 8}};
  ASSERT_TRUE(store_->SetValues(updates));
  EXPECT_EQ(QueueIds(), (std::vector<std::string>{"crater", "dune-1", "dune-10"}));
  EXPECT_EQ(Ids(store_->PlanPass(250).value()), (std::vector<std::string>{"crater", "dune-1"}));
}

TEST_F(DownlinkTest, ACorruptPayloadIsSkippedReportedAndThePassGoesOn) {
  Put("first", 9, 0, 300);
  Put("rotten", 8, 0, 300);
  Put("missing", 7, 0, 300);
  Put("after", 6, 0, 300);
  const std::string rotten = store_->Get("rotten")->payload_file;
  const std::string missing = store_->Get("missing")->payload_file;
  FlipByte(rotten, 7);
  std::filesystem::remove(missing);
  auto pass = store_->PlanPass(900);
  ASSERT_TRUE(pass) << pass.error().message;
  EXPECT_EQ(Ids(*pass), (std::vector<std::string>{"first", "after"}))
      << "the bad ones take no budget";
  ASSERT_EQ(pass->skipped_corrupt.size(), 2u);
  EXPECT_EQ(pass->skipped_corrupt[0].id, "rotten");
  EXPECT_EQ(pass->skipped_corrupt[0].file, rotten);
  EXPECT_NE(pass->skipped_corrupt[0].reason.find("checksum mismatch"), std::string::npos);
  EXPECT_EQ(pass->skipped_corrupt[1].id, "missing");
  EXPECT_EQ(pass->skipped_corrupt[1].file, missing);
  EXPECT_EQ(pass->deferred_count, 0);
  const std::string json = ManifestToJson(*pass);
  EXPECT_NE(json.find("\"skipped_corrupt\""), std::string::npos);
  EXPECT_NE(json.find(rotten), std::string::npos);
  // A skipped product is not in the pass, so it cannot be acknowledged from it.
  DownlinkAck ack = AckOf(*pass);
  ack.manifest.selected.push_back(ItemOf("rotten"));
  auto refused = store_->Acknowledge(ack);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("selected[2].id: product \"rotten\" was not selected"),
            std::string::npos)
      << refused.error().message;
}

TEST_F(DownlinkTest, ABadPayloadGivesItsBytesToTheProductsAfterIt) {
  // Many products with bad payloads scattered through the queue: the pass is the budget rule's
  // walk with the bad ones taking nothing.
  ProductStoreOptions fast;
  fast.sync_payloads = false;
  store_.reset();
  store_.emplace(ProductStore::Open(store_dir(), fast).value());
  Rng rng(23);
  std::vector<std::string> payloads;
  std::vector<DataProduct> products;
  for (int i = 0; i < 5000; ++i) {
    products.push_back(MakeProduct(Pid(i), rng.UniformInt(0, 20), rng.UniformInt(0, 50)));
    payloads.push_back(MakePayload(static_cast<std::size_t>(rng.UniformInt(1, 64))));
  }
  std::vector<ProductToPut> batch;
  for (std::size_t i = 0; i < products.size(); ++i) {
    batch.push_back(
        {products[i],
         std::span(reinterpret_cast<const std::uint8_t*>(payloads[i].data()), payloads[i].size())});
  }
  ASSERT_TRUE(store_->PutBatch(batch));
  const auto queue = store_->Queue().value();
  std::set<std::string> bad;
  for (std::size_t k = 7; k < queue.size(); k += 397) {
    FlipByte(queue[k].payload_file, 0);
    bad.insert(queue[k].product.id);
  }
  for (const std::uint64_t budget :
       {std::uint64_t{20'000}, std::uint64_t{150'000}, std::uint64_t{1'000'000}}) {
    auto pass = store_->PlanPass(budget);
    ASSERT_TRUE(pass) << pass.error().message;
    std::vector<std::string> expected, expected_bad;
    std::uint64_t left = budget;
    for (const auto& p : queue) {
      if (p.product.bytes > left) continue;
      if (bad.count(p.product.id)) {
        expected_bad.push_back(p.product.id);
        continue;
      }
      expected.push_back(p.product.id);
      left -= p.product.bytes;
    }
    EXPECT_EQ(Ids(*pass), expected) << "budget " << budget;
    std::vector<std::string> skipped;
    for (const auto& problem : pass->skipped_corrupt) skipped.push_back(problem.id);
    EXPECT_EQ(skipped, expected_bad) << "budget " << budget;
    EXPECT_EQ(pass->deferred_count,
              static_cast<std::int64_t>(queue.size() - expected.size() - expected_bad.size()));
  }
}

TEST_F(DownlinkTest, AckRefusesAnotherStoresManifestAnUnknownPassAndUnknownIds) {
  Put("a", 2, 0, 100);
  Put("b", 1, 0, 100);
  auto pass = store_->PlanPass(150).value();  // only a
  ASSERT_EQ(Ids(pass), std::vector<std::string>{"a"});
  auto expect_refused = [&](const DownlinkAck& ack, const std::string& text) {
    auto r = store_->Acknowledge(ack);
    ASSERT_FALSE(r) << text;
    EXPECT_NE(r.error().message.find(text), std::string::npos) << r.error().message;
  };
  DownlinkAck other = AckOf(pass);
  other.manifest.store_id = "0123456789abcdef0123456789abcdef";
  expect_refused(other, "manifest.json: store_id: expected \"" + store_->store_id());
  DownlinkAck future = AckOf(pass);
  future.manifest.pass = 99;
  expect_refused(future, "manifest.json: pass: expected a pass the store");
  DownlinkAck unknown = AckOf(pass);
  unknown.manifest.selected.push_back(unknown.manifest.selected[0]);
  unknown.manifest.selected[1].id = "zzz";
  expect_refused(unknown, "manifest.json: selected[1].id: no product \"zzz\"");
  DownlinkAck not_in_pass = AckOf(pass);
  not_in_pass.manifest.selected = {ItemOf("b")};
  expect_refused(not_in_pass, "selected[0].id: product \"b\" was not selected in pass 1");
  EXPECT_EQ(store_->UnsentCount().value(), 2) << "a refused ack marks nothing";
}

TEST_F(DownlinkTest, AckRefusesAManifestWhoseFieldsDifferFromTheStoreAndMarksNothing) {
  Put("a", 3, 10, 100);
  Put("b", 2, 20, 100);
  Put("huge", 1, 30, 5000);
  const DownlinkPass pass = store_->PlanPass(1000).value();
  ASSERT_EQ(Ids(pass), (std::vector<std::string>{"a", "b"}));
  ASSERT_TRUE(store_->SetValue("b", 7)) << "re-prioritized after the pass: its ack still holds";
  // Each edit is on the second product (or the pass), so the first must not be marked either.
  const std::vector<std::pair<std::string, std::function<void(DownlinkPass&)>>> edits = {
      {"selected[1] (product \"b\").bytes: expected 100",
       [](auto& m) { m.selected[1].bytes = 99; }},
      {"selected[1] (product \"b\").crc32: expected", [](auto& m) { m.selected[1].crc32 ^= 1; }},
      {"selected[1] (product \"b\").kind: expected image",
       [](auto& m) { m.selected[1].kind = ProductKind::kSummary; }},
      {"selected[1] (product \"b\").created_s: expected 20",
       [](auto& m) { m.selected[1].created_s = 21; }},
      {"selected[1] (product \"b\").value: expected 2", [](auto& m) { m.selected[1].value = 7; }},
      {"budget_bytes: expected 1000", [](auto& m) { m.budget_bytes = 2000; }},
      {"total_bytes: expected 200", [](auto& m) { m.total_bytes = 100; }},
      {"deferred_count: expected 1", [](auto& m) { m.deferred_count = 0; }},
      {"oversize_count: expected 1", [](auto& m) { m.oversize_count = 0; }},
      {"skipped_corrupt: expected []",
       [](auto& m) {
         m.skipped_corrupt.push_back({"a", "x.bin", "made up"});
       }},
  };
  for (const auto& [text, edit] : edits) {
    DownlinkAck ack = AckOf(pass);
    edit(ack.manifest);
    // Through the JSON, as the ground's file arrives.
    auto parsed = ParseManifest(ManifestToJson(ack.manifest), "manifest.json");
    ASSERT_TRUE(parsed) << parsed.error().message;
    auto refused = store_->Acknowledge(*parsed);
    ASSERT_FALSE(refused) << text;
    EXPECT_NE(refused.error().message.find("manifest.json: " + text), std::string::npos)
        << refused.error().message;
    EXPECT_EQ(store_->UnsentCount().value(), 3) << text << ": a refused ack marks nothing";
  }
  ASSERT_TRUE(store_->Acknowledge(AckOf(pass)));
  EXPECT_EQ(store_->UnsentCount().value(), 1);
}

TEST_F(DownlinkTest, AckRefusesAnotherStoresManifestWithItsStoreIdEdited) {
  Put("a", 3, 10, 100);
  const DownlinkPass ours = store_->PlanPass(1000).value();
  // Another store with a product of the same id and its own pass 1.
  auto other = ProductStore::Open((dir_ / "other").string());
  ASSERT_TRUE(other) << other.error().message;
  ASSERT_TRUE(other->Put(MakeProduct("a", 3, 10), MakePayload(100, 2)));
  DownlinkPass theirs = other->PlanPass(1000).value();
  ASSERT_EQ(theirs.pass, ours.pass);
  theirs.store_id = store_->store_id();
  auto ack = ParseManifest(ManifestToJson(theirs), "manifest.json");
  ASSERT_TRUE(ack) << ack.error().message;
  auto refused = store_->Acknowledge(*ack);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("manifest.json: selected[0] (product \"a\").crc32"),
            std::string::npos)
      << refused.error().message;
  EXPECT_EQ(store_->UnsentCount().value(), 1);
}

TEST(DownlinkManifest, EveryFieldIsRequired) {
  DownlinkPass pass;
  pass.store_id = "abc";
  pass.pass = 1;
  pass.selected.push_back({"x", ProductKind::kImage, 10, 1.5, 2, 0xdeadbeef});
  const nlohmann::json full = nlohmann::json::parse(ManifestToJson(pass));
  for (const char* key : {"format", "store_id", "pass", "budget_bytes", "total_bytes", "selected",
                          "deferred_count", "oversize_count", "skipped_corrupt"}) {
    nlohmann::json doc = full;
    doc.erase(key);
    auto r = ParseManifest(doc.dump(), "m.json");
    ASSERT_FALSE(r) << key;
    EXPECT_NE(r.error().message.find(std::string("m.json: ") + key + ": missing"),
              std::string::npos)
        << r.error().message;
  }
  for (const char* key : {"id", "kind", "bytes", "value", "created_s", "crc32"}) {
    nlohmann::json doc = full;
    doc["selected"][0].erase(key);
    auto r = ParseManifest(doc.dump(), "m.json");
    ASSERT_FALSE(r) << key;
    EXPECT_NE(r.error().message.find(std::string("m.json: selected[0].") + key + ": missing"),
              std::string::npos)
        << r.error().message;
  }
  nlohmann::json bad_crc = full;
  bad_crc["selected"][0]["crc32"] = "xyz";
  auto r = ParseManifest(bad_crc.dump(), "m.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("m.json: selected[0].crc32: expected 8 hexadecimal digits"),
            std::string::npos)
      << r.error().message;
}

TEST(DownlinkManifest, JsonCarriesTheFieldsAndReadsBack) {
  DownlinkPass pass;
  pass.store_id = "abc";
  pass.pass = 4;
  pass.budget_bytes = 1000;
  pass.total_bytes = 700;
  pass.selected = {{"s1", ProductKind::kSummary, 200, 9.5, 10, 0xdeadbeef},
                   {"img/7", ProductKind::kImage, 500, 3, 20, 1},
                   {R"(odd "id" \ here)", ProductKind::kMosaic, 0, 0.125, 1e9, 2}};
  pass.skipped_corrupt = {{"bad", "/tmp/caf\xc3\xa9/\"x\".bin", "checksum mismatch"}};
  pass.deferred_count = 12;
  const std::string json = ManifestToJson(pass);
  for (const char* field :
       {"\"budget_bytes\": 1000", "\"deferred_count\": 12", "\"pass\": 4", "\"kind\": \"summary\"",
        "\"crc32\": \"deadbeef\"", "\"value\": 9.5", "\"total_bytes\": 700"}) {
    EXPECT_NE(json.find(field), std::string::npos) << field << "\n" << json;
  }
  EXPECT_LT(json.find("\"s1\""), json.find("\"img/7\"")) << "send order";
  auto ack = ParseManifest(json, "m.json");
  ASSERT_TRUE(ack) << ack.error().message;
  const DownlinkPass& m = ack->manifest;
  EXPECT_EQ(m.store_id, "abc");
  EXPECT_EQ(m.pass, 4);
  EXPECT_EQ(m.budget_bytes, 1000u);
  EXPECT_EQ(m.total_bytes, 700u);
  EXPECT_EQ(m.deferred_count, 12);
  EXPECT_EQ(m.oversize_count, 0);
  ASSERT_EQ(m.selected.size(), pass.selected.size());
  for (std::size_t i = 0; i < m.selected.size(); ++i) {
    const ManifestItem& got = m.selected[i];
    const ManifestItem& want = pass.selected[i];
    EXPECT_EQ(got.id, want.id);
    EXPECT_EQ(got.kind, want.kind);
    EXPECT_EQ(got.bytes, want.bytes);
    EXPECT_EQ(got.value, want.value);
    EXPECT_EQ(got.created_s, want.created_s);
    EXPECT_EQ(got.crc32, want.crc32);
  }
  ASSERT_EQ(m.skipped_corrupt.size(), 1u);
  EXPECT_EQ(m.skipped_corrupt[0].file, pass.skipped_corrupt[0].file);
  EXPECT_EQ(m.skipped_corrupt[0].reason, "checksum mismatch");
  EXPECT_EQ(ack->source, "m.json");
}

TEST(DownlinkManifest, MalformedManifestsNameTheFileAndField) {
  DownlinkPass pass;
  pass.store_id = "s";
  pass.pass = 1;
  pass.selected = {{"a", ProductKind::kImage, 3, 1, 0, 7}, {"b", ProductKind::kImage, 3, 1, 0, 8}};
  const nlohmann::json base = nlohmann::json::parse(ManifestToJson(pass));
  auto with = [&](const nlohmann::json::json_pointer& at, nlohmann::json value) {
    nlohmann::json doc = base;
    doc[at] = std::move(value);
    return doc.dump();
  };
  using Ptr = nlohmann::json::json_pointer;
  const std::map<std::string, std::string> cases = {
      {"{not json", "m.json: not valid JSON"},
      {"[1, 2]", "m.json: expected a manifest object"},
      {with(Ptr("/store_id"), ""), "m.json: store_id: expected a non-empty string"},
      {with(Ptr("/pass"), 0), "m.json: pass: expected a whole number >= 1, got 0"},
      {with(Ptr("/pass"), "1"), "m.json: pass:"},
      {with(Ptr("/budget_bytes"), -1), "m.json: budget_bytes: expected a whole number >= 0"},
      {with(Ptr("/selected"), 5), "m.json: selected: expected an array"},
      {with(Ptr("/selected/1"), 3), "m.json: selected[1]: expected an object"},
      {with(Ptr("/selected/1/id"), 5), "m.json: selected[1].id:"},
      {with(Ptr("/selected/1/id"), "a"), "m.json: selected[1].id: \"a\" is listed twice"},
      {with(Ptr("/selected/1/kind"), "photo"), "m.json: selected[1].kind"},
      {with(Ptr("/selected/1/bytes"), 1.5), "m.json: selected[1].bytes: expected a whole number"},
      {with(Ptr("/selected/0/value"), "high"),
       "m.json: selected[0].value: expected a finite number"},
      {with(Ptr("/selected/0/crc32"), "0000000g"), "m.json: selected[0].crc32: expected 8"},
      {with(Ptr("/skipped_corrupt"), nlohmann::json::array({1})),
       "m.json: skipped_corrupt[0]: expected an object"},
      {with(Ptr("/format"), "other"), "m.json: format: expected"},
  };
  for (const auto& [text, expected] : cases) {
    auto ack = ParseManifest(text, "m.json");
    ASSERT_FALSE(ack) << text;
    EXPECT_NE(ack.error().message.find(expected), std::string::npos)
        << text << " -> " << ack.error().message;
  }
  EXPECT_FALSE(ReadManifestFile("/nonexistent/m.json"));
}

}  // namespace
}  // namespace aeroasis
