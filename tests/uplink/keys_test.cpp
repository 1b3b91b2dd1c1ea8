// The ground's key files: generation, the secret key's permissions, and strict reading.
#include "aeroasis/uplink/keys.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "uplink/uplink_test_util.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::SeededKeys;
using testing::UplinkTest;

TEST_F(UplinkTest, WrittenKeysReadBackAndTheSecretIsOwnerOnly) {
  auto keys = GenerateUplinkKeys("field-demo");
  ASSERT_TRUE(keys) << keys.error().message;
  const std::string dir = (dir_ / "keys").string();
  ASSERT_TRUE(WriteUplinkKeys(*keys, dir));
  struct stat st {};
  ASSERT_EQ(::stat((fs::path(dir) / kUplinkSecretKeyFile).c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  auto pub = LoadPublicKey((fs::path(dir) / kUplinkPublicKeyFile).string());
  ASSERT_TRUE(pub) << pub.error().message;
  EXPECT_EQ(pub->bytes, keys->public_key.bytes);
  EXPECT_EQ(pub->mission, "field-demo");
  auto secret = LoadSecretKey((fs::path(dir) / kUplinkSecretKeyFile).string());
  ASSERT_TRUE(secret) << secret.error().message;
  EXPECT_EQ(secret->bytes(), keys->secret_key.bytes());
  // Never replaced.
  auto again = GenerateUplinkKeys("field-demo");
  auto refused = WriteUplinkKeys(*again, dir);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("already exists"), std::string::npos);
  EXPECT_EQ(LoadPublicKey((fs::path(dir) / kUplinkPublicKeyFile).string())->bytes,
            keys->public_key.bytes);
}

TEST_F(UplinkTest, TwoGeneratedKeysDifferAndASeedAlwaysGivesTheSameKey) {
  EXPECT_NE(GenerateUplinkKeys("m")->public_key.bytes, GenerateUplinkKeys("m")->public_key.bytes);
  EXPECT_EQ(SeededKeys(3).public_key.bytes, SeededKeys(3).public_key.bytes);
  EXPECT_FALSE(GenerateUplinkKeys("bad mission id"));
}

TEST_F(UplinkTest, ASecretKeyOthersCanReadIsRefused) {
  const std::string dir = (dir_ / "keys").string();
  ASSERT_TRUE(WriteUplinkKeys(SeededKeys(1), dir));
  const std::string path = (fs::path(dir) / kUplinkSecretKeyFile).string();
  ASSERT_EQ(::chmod(path.c_str(), 0644), 0);
  auto key = LoadSecretKey(path);
  ASSERT_FALSE(key);
  EXPECT_NE(key.error().message.find("permissions: expected 0600"), std::string::npos)
      << key.error().message;
}

TEST_F(UplinkTest, DamagedKeyFilesNameTheFieldAndNeverEchoTheSecret) {
  const UplinkKeyPair keys = SeededKeys(1);
  const std::string pub = FormatPublicKey(keys.public_key);
  const std::string secret = FormatSecretKey(keys.secret_key);
  // A changed public key no longer matches its id.
  std::string edited = pub;
  edited[edited.size() - 2] = edited[edited.size() - 2] == '0' ? '1' : '0';
  auto p = ParsePublicKey(edited, "ground.pub");
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("ground.pub: key:"), std::string::npos) << p.error().message;
  EXPECT_FALSE(ParsePublicKey(pub.substr(0, pub.size() - 1), "ground.pub"));
  EXPECT_FALSE(ParsePublicKey(secret, "ground.pub"));
  // A secret key whose public half was damaged.
  std::string damaged = secret;
  damaged[damaged.size() - 2] = damaged[damaged.size() - 2] == '0' ? '1' : '0';
  auto s = ParseSecretKey(damaged, "ground.key");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("ground.key: secret_key"), std::string::npos);
  std::string bad_hex = secret;
  bad_hex[bad_hex.find("secret_key: ") + 12] = 'Z';
  auto h = ParseSecretKey(bad_hex, "ground.key");
  ASSERT_FALSE(h);
  const std::string secret_hex = secret.substr(secret.find("secret_key: ") + 13, 40);
  EXPECT_EQ(h.error().message.find(secret_hex), std::string::npos) << h.error().message;
  EXPECT_TRUE(ParsePublicKey(pub, "ground.pub"));
  EXPECT_TRUE(ParseSecretKey(secret, "ground.key"));
}

}  // namespace
}  // namespace aeroasis
