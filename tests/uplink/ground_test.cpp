// The ground's signing of payload files (uplink/ground.hpp): the kind read from the file, the
// payload check the owner of the kind supplies, and a message file never replaced.
#include "aeroasis/uplink/ground.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "aeroasis/uplink/keys.hpp"
#include "common/temp_dir.hpp"
#include "uplink/uplink_test_util.hpp"

namespace aeroasis {
namespace {

void WriteText(const std::filesystem::path& file, const std::string& text) {
  std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
}

Status AcceptAll(UplinkPayloadKind, const std::string&, const std::string&) { return Ok(); }

class GroundSigning : public ::testing::Test {
 protected:
  void SetUp() override {
    keys_ = testing::SeededKeys(7);
    ASSERT_TRUE(WriteUplinkKeys(keys_, (dir_ / "keys").string()));
    request_.key_path = (dir_ / "keys" / kUplinkSecretKeyFile).string();
    request_.sequence = 4;
    request_.effective_at_s = 120;
    request_.payload_path = (dir_ / "payload.yaml").string();
    request_.out_path = (dir_ / "msgs" / "004.msg").string();
  }

  testing::UniqueTempDir dir_{"uplink_ground"};
  UplinkKeyPair keys_;
  UplinkSignRequest request_;
};

TEST_F(GroundSigning, TheKindComesFromTheFileAndTheMessageVerifiesWithTheGroundsKey) {
  WriteText(request_.payload_path, "withdraw:\n  - {id: a, reason: done}\n");
  auto signed_message = SignUplinkPayloadFile(request_, AcceptAll);
  ASSERT_TRUE(signed_message) << signed_message.error().message;
  EXPECT_EQ(signed_message->key_id, keys_.public_key.KeyId());
  ASSERT_TRUE(WriteUplinkMessageFile(request_.out_path, signed_message->bytes));
  auto bytes = ReadUplinkMessageFile(request_.out_path);
  ASSERT_TRUE(bytes) << bytes.error().message;
  auto m = VerifyUplinkMessage(*bytes, request_.out_path, keys_.public_key, "field-demo");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->kind, UplinkPayloadKind::kWithdrawGoals);
  EXPECT_EQ(m->sequence, 4u);
  EXPECT_EQ(m->effective_at_s, 120);
}

TEST_F(GroundSigning, APayloadOfNeitherOrBothKindsIsRefusedNamingTheFile) {
  WriteText(request_.payload_path, "reboot: now\n");
  auto neither = SignUplinkPayloadFile(request_, AcceptAll);
  ASSERT_FALSE(neither);
  EXPECT_NE(neither.error().message.find(request_.payload_path + ": expected a goal file"),
            std::string::npos)
      << neither.error().message;
  WriteText(request_.payload_path, "goals: []\nwithdraw: []\n");
  auto both = SignUplinkPayloadFile(request_, AcceptAll);
  ASSERT_FALSE(both);
  EXPECT_NE(both.error().message.find("got both"), std::string::npos) << both.error().message;
}

TEST_F(GroundSigning, ThePayloadCheckDecidesAndSeesTheKindGiven) {
  WriteText(request_.payload_path, testing::kOneGoal);
  request_.kind = UplinkPayloadKind::kWithdrawGoals;  // given: the file's key is not read
  UplinkPayloadKind seen = UplinkPayloadKind::kGoals;
  auto refused = SignUplinkPayloadFile(
      request_, [&](UplinkPayloadKind kind, const std::string&, const std::string& source) {
        seen = kind;
        return Status(Fail(source + ": withdraw: expected a list"));
      });
  ASSERT_FALSE(refused);
  EXPECT_EQ(seen, UplinkPayloadKind::kWithdrawGoals);
  EXPECT_EQ(refused.error().message, request_.payload_path + ": withdraw: expected a list");
}

TEST_F(GroundSigning, AnExistingMessageFileIsNeverReplaced) {
  WriteText(request_.payload_path, testing::kOneGoal);
  std::filesystem::create_directories(dir_ / "msgs");
  WriteText(request_.out_path, "sent earlier");
  auto refused = SignUplinkPayloadFile(request_, AcceptAll);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("already exists"), std::string::npos);
  std::ifstream in(request_.out_path);
  std::string kept((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(kept, "sent earlier");
}

}  // namespace
}  // namespace aeroasis
