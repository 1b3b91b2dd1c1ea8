// The signed message format: sign and verify round trip, and every stateless rejection.
#include "aeroasis/uplink/message.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include "uplink/uplink_test_util.hpp"

namespace aeroasis {
namespace {

using testing::kOneGoal;
using testing::SeededKeys;
using testing::Signed;

// Where `field` begins in a message (its line), for targeted tampering.
std::size_t FieldOffset(const std::string& message, const std::string& field) {
  const std::size_t at = message.find("\n" + field + ": ");
  EXPECT_NE(at, std::string::npos) << field;
  return at + 1 + field.size() + 2;
}

UplinkRejection RejectionOf(const std::string& bytes, const UplinkKeyPair& keys) {
  auto verified = VerifyUplinkMessage(bytes, "msg", keys.public_key, "field-demo");
  EXPECT_FALSE(verified) << "accepted: " << bytes;
  return verified ? UplinkRejection::kMalformed : verified.error().reason;
}

TEST(UplinkMessage, SignThenVerifyRoundTripsEveryField) {
  const UplinkKeyPair keys = SeededKeys(1);
  const std::string bytes = Signed(keys, 42, 123.25, kOneGoal);
  auto m = VerifyUplinkMessage(bytes, "msg", keys.public_key, "field-demo");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->mission, "field-demo");
  EXPECT_EQ(m->sequence, 42u);
  EXPECT_EQ(m->effective_at_s, 123.25);
  EXPECT_EQ(m->kind, UplinkPayloadKind::kGoals);
  EXPECT_EQ(m->payload, kOneGoal);
  // The header is readable text and names the signing key.
  EXPECT_EQ(
      bytes.rfind("aeroasis-uplink 1\nmission: field-demo\nkey: " + keys.public_key.KeyId(), 0),
      0u);
}

TEST(UplinkMessage, AnyPayloadBytesAndAnyExactTimeRoundTrip) {
  const UplinkKeyPair keys = SeededKeys(2);
  std::string binary;
  for (int i = 0; i < 256; ++i) binary += static_cast<char>(i);
  for (double t : {0.0, 0.1, 1e-3, 3599.999, 1e9}) {
    const std::string bytes =
        Signed(keys, 7, t, binary + "\n\nsignature: x\n", UplinkPayloadKind::kWithdrawGoals);
    auto m = VerifyUplinkMessage(bytes, "msg", keys.public_key, "field-demo");
    ASSERT_TRUE(m) << m.error().message;
    EXPECT_EQ(m->effective_at_s, t);
    EXPECT_EQ(m->payload, binary + "\n\nsignature: x\n");
    EXPECT_EQ(m->kind, UplinkPayloadKind::kWithdrawGoals);
  }
}

TEST(UplinkMessage, AFlippedBitInThePayloadIsTampered) {
  const UplinkKeyPair keys = SeededKeys(1);
  std::string bytes = Signed(keys, 1);
  bytes[bytes.find("uplinked-1")] ^= 0x01;
  EXPECT_EQ(RejectionOf(bytes, keys), UplinkRejection::kTampered);
}

TEST(UplinkMessage, AnEditedHeaderFieldIsTampered) {
  const UplinkKeyPair keys = SeededKeys(1);
  std::string bytes = Signed(keys, 1);
  bytes[FieldOffset(bytes, "sequence")] = '9';
  EXPECT_EQ(RejectionOf(bytes, keys), UplinkRejection::kTampered);
}

TEST(UplinkMessage, AFlippedBitInTheSignatureIsForged) {
  const UplinkKeyPair keys = SeededKeys(1);
  std::string bytes = Signed(keys, 1);
  char& c = bytes[FieldOffset(bytes, "signature") + 10];
  c = c == '0' ? '1' : '0';
  auto verified = VerifyUplinkMessage(bytes, "msg", keys.public_key, "field-demo");
  ASSERT_FALSE(verified);
  EXPECT_EQ(verified.error().reason, UplinkRejection::kForged);
  EXPECT_NE(verified.error().message.find("msg: signature"), std::string::npos)
      << verified.error().message;
}

TEST(UplinkMessage, AConsistentDigestWithAnotherKeysSignatureIsForged) {
  // The digest is public arithmetic: an attacker can make it match. Only the signature decides:
  // the ground's header, payload and digest with a signature made by another key.
  const UplinkKeyPair keys = SeededKeys(1);
  const UplinkKeyPair attacker = SeededKeys(9);
  const std::string genuine = Signed(keys, 1);
  const std::string theirs = Signed(attacker, 1);
  const std::string spliced = genuine.substr(0, FieldOffset(genuine, "signature")) +
                              theirs.substr(FieldOffset(theirs, "signature"));
  EXPECT_EQ(RejectionOf(spliced, keys), UplinkRejection::kForged);
  // Editing the key id of the attacker's own message to the ground's breaks its digest.
  std::string edited = theirs;
  edited.replace(FieldOffset(edited, "key"), 16, keys.public_key.KeyId());
  EXPECT_EQ(RejectionOf(edited, keys), UplinkRejection::kTampered);
}

TEST(UplinkMessage, SignedWithAnotherKeyIsWrongKey) {
  const UplinkKeyPair keys = SeededKeys(1);
  const UplinkKeyPair other = SeededKeys(2);
  EXPECT_EQ(RejectionOf(Signed(other, 1), keys), UplinkRejection::kWrongKey);
}

TEST(UplinkMessage, AuthenticButForAnotherMissionIsWrongMission) {
  const UplinkKeyPair keys = SeededKeys(1);
  auto verified = VerifyUplinkMessage(Signed(keys, 1), "msg", keys.public_key, "titan-huygens");
  ASSERT_FALSE(verified);
  EXPECT_EQ(verified.error().reason, UplinkRejection::kWrongMission);
}

TEST(UplinkMessage, EveryTruncationIsRejected) {
  const UplinkKeyPair keys = SeededKeys(1);
  const std::string bytes = Signed(keys, 1);
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    auto verified = VerifyUplinkMessage(bytes.substr(0, n), "msg", keys.public_key, "field-demo");
    ASSERT_FALSE(verified) << "accepted a message cut to " << n << " bytes";
    EXPECT_EQ(verified.error().reason, UplinkRejection::kMalformed) << n;
  }
  // The payload cut short names the field.
  const std::size_t payload_at = bytes.find("\n\n") + 2;
  auto cut =
      VerifyUplinkMessage(bytes.substr(0, payload_at + 5), "msg", keys.public_key, "field-demo");
  ASSERT_FALSE(cut);
  EXPECT_NE(cut.error().message.find("msg: payload: expected"), std::string::npos)
      << cut.error().message;
}

TEST(UplinkMessage, GarbageAndTrailingBytesAreMalformed) {
  const UplinkKeyPair keys = SeededKeys(1);
  std::mt19937_64 rng(17);
  for (int i = 0; i < 200; ++i) {
    std::string garbage(static_cast<std::size_t>(rng() % 600), '\0');
    for (char& c : garbage) c = static_cast<char>(rng());
    EXPECT_EQ(RejectionOf(garbage, keys), UplinkRejection::kMalformed);
  }
  EXPECT_EQ(RejectionOf(Signed(keys, 1) + "\n", keys), UplinkRejection::kMalformed);
  EXPECT_EQ(RejectionOf("", keys), UplinkRejection::kMalformed);
  const std::string huge(kMaxUplinkMessageBytes + 1, 'a');
  EXPECT_EQ(RejectionOf(huge, keys), UplinkRejection::kMalformed);
}

TEST(UplinkMessage, AnotherFormatVersionIsUnsupported) {
  const UplinkKeyPair keys = SeededKeys(1);
  std::string bytes = Signed(keys, 1);
  bytes.replace(0, std::string("aeroasis-uplink 1").size(), "aeroasis-uplink 2");
  EXPECT_EQ(RejectionOf(bytes, keys), UplinkRejection::kUnsupportedVersion);
}

TEST(UplinkMessage, MalformedFieldsNameTheField) {
  const UplinkKeyPair keys = SeededKeys(1);
  const std::string good = Signed(keys, 5);
  const auto with = [&](const std::string& field, const std::string& value) {
    std::string bytes = good;
    const std::size_t at = FieldOffset(bytes, field);
    bytes.replace(at, bytes.find('\n', at) - at, value);
    return bytes;
  };
  for (const auto& [field, value] :
       std::vector<std::pair<std::string, std::string>>{{"sequence", "0"},
                                                        {"sequence", "05"},
                                                        {"sequence", "-5"},
                                                        {"sequence", "99999999999999999999"},
                                                        {"effective_at_s", "1e3"},
                                                        {"effective_at_s", "nan"},
                                                        {"effective_at_s", "-1"},
                                                        {"kind", "reboot"},
                                                        {"mission", "field demo"},
                                                        {"key", "ABCDEF0123456789"},
                                                        {"payload_bytes", "x"}}) {
    auto verified = VerifyUplinkMessage(with(field, value), "msg", keys.public_key, "field-demo");
    ASSERT_FALSE(verified) << field << "=" << value;
    EXPECT_EQ(verified.error().reason, UplinkRejection::kMalformed) << field << "=" << value;
    EXPECT_NE(verified.error().message.find("msg: " + field), std::string::npos)
        << verified.error().message;
  }
}

TEST(UplinkMessage, EveryOneOfAThousandSeededBitFlipsIsRejected) {
  const UplinkKeyPair keys = SeededKeys(1);
  const std::string good = Signed(keys, 3, 60, kOneGoal);
  std::mt19937_64 rng(20261218);
  std::set<UplinkRejection> seen;
  for (int i = 0; i < 1000; ++i) {
    std::string bytes = good;
    // One to three flipped bits anywhere in the message.
    const int flips = 1 + static_cast<int>(rng() % 3);
    for (int f = 0; f < flips; ++f) {
      bytes[rng() % bytes.size()] ^= static_cast<char>(1u << (rng() % 8));
    }
    if (bytes == good) continue;  // two flips that cancel
    auto verified = VerifyUplinkMessage(bytes, "msg", keys.public_key, "field-demo");
    ASSERT_FALSE(verified) << "flip " << i << " accepted";
    seen.insert(verified.error().reason);
  }
  // The flips reach every part: structure, key id, content and signature.
  EXPECT_TRUE(seen.count(UplinkRejection::kMalformed));
  EXPECT_TRUE(seen.count(UplinkRejection::kTampered));
  EXPECT_TRUE(seen.count(UplinkRejection::kForged));
}

TEST(UplinkMessage, SigningRefusesAnotherMissionAndOutOfRangeFields) {
  const UplinkKeyPair keys = SeededKeys(1);
  UplinkMessage m;
  m.mission = "titan-huygens";
  m.sequence = 1;
  EXPECT_FALSE(SignUplinkMessage(m, keys.secret_key));
  m.mission = "field-demo";
  m.sequence = 0;
  EXPECT_FALSE(SignUplinkMessage(m, keys.secret_key));
  m.sequence = 1;
  m.effective_at_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(SignUplinkMessage(m, keys.secret_key));
  m.effective_at_s = 0;
  m.payload.assign(kMaxUplinkMessageBytes, 'x');
  EXPECT_FALSE(SignUplinkMessage(m, keys.secret_key));
}

}  // namespace
}  // namespace aeroasis
