// The onboard receiver: the anti-replay sequence window, persisted before a message takes effect.
#include "aeroasis/uplink/receiver.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "uplink/uplink_test_util.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::SeededKeys;
using testing::Signed;
using testing::UplinkTest;

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class UplinkReceiverTest : public UplinkTest {
 protected:
  UplinkReceiver Open(UplinkReceiverOptions options = {}) {
    auto r = UplinkReceiver::Open(keys_.public_key, "field-demo", state_path(), options);
    EXPECT_TRUE(r) << r.error().message;
    return std::move(*r);
  }
  UplinkRejection RejectionOf(UplinkReceiver& r, const std::string& bytes) {
    auto m = r.Accept(bytes, "msg");
    EXPECT_FALSE(m) << "accepted sequence " << m->sequence;
    return m ? UplinkRejection::kMalformed : m.error().reason;
  }

  UplinkKeyPair keys_ = SeededKeys(1);
};

TEST_F(UplinkReceiverTest, AcceptsIncreasingSequenceNumbersWithGapsInsideTheWindow) {
  UplinkReceiver r = Open();
  for (std::uint64_t seq : {1, 2, 5, 69}) {
    auto m = r.Accept(Signed(keys_, seq), "msg");
    ASSERT_TRUE(m) << m.error().message;
    EXPECT_EQ(m->sequence, seq);
    EXPECT_EQ(r.highest_accepted(), seq);
  }
}

TEST_F(UplinkReceiverTest, ARepeatedMessageIsReplayedAndChangesNothing) {
  UplinkReceiver r = Open();
  const std::string msg = Signed(keys_, 3);
  ASSERT_TRUE(r.Accept(msg, "msg"));
  const std::string state = ReadText(state_path());
  auto again = r.Accept(msg, "msg-copy");
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().reason, UplinkRejection::kReplayed);
  EXPECT_NE(again.error().message.find("msg-copy: sequence: 3 was already accepted"),
            std::string::npos)
      << again.error().message;
  EXPECT_EQ(ReadText(state_path()), state);
  EXPECT_EQ(r.highest_accepted(), 3u);
}

TEST_F(UplinkReceiverTest, ASkippedNumberBelowTheLastAcceptedIsBelowWindow) {
  UplinkReceiver r = Open();
  ASSERT_TRUE(r.Accept(Signed(keys_, 5), "msg"));
  EXPECT_EQ(RejectionOf(r, Signed(keys_, 4)), UplinkRejection::kBelowWindow);
  EXPECT_EQ(RejectionOf(r, Signed(keys_, 5)), UplinkRejection::kReplayed);
}

TEST_F(UplinkReceiverTest, ANumberTooFarAheadIsOutOfWindow) {
  UplinkReceiverOptions options;
  options.sequence_window = 10;
  UplinkReceiver r = Open(options);
  EXPECT_EQ(RejectionOf(r, Signed(keys_, 11)), UplinkRejection::kAheadOfWindow);
  ASSERT_TRUE(r.Accept(Signed(keys_, 10), "msg"));
  EXPECT_EQ(RejectionOf(r, Signed(keys_, 21)), UplinkRejection::kAheadOfWindow);
  EXPECT_TRUE(r.Accept(Signed(keys_, 20), "msg"));
  EXPECT_FALSE(fs::exists(state_path() + ".tmp"));
}

TEST_F(UplinkReceiverTest, ForgedTamperedAndForeignMessagesNeverMoveTheWindow) {
  UplinkReceiver r = Open();
  ASSERT_TRUE(r.Accept(Signed(keys_, 1), "msg"));
  const std::string state = ReadText(state_path());
  std::string tampered = Signed(keys_, 2);
  tampered[tampered.find("uplinked-1")] ^= 0x04;
  EXPECT_EQ(RejectionOf(r, tampered), UplinkRejection::kTampered);
  EXPECT_EQ(RejectionOf(r, Signed(SeededKeys(2), 2)), UplinkRejection::kWrongKey);
  const UplinkKeyPair other_mission = SeededKeys(1, "titan-huygens");
  EXPECT_EQ(RejectionOf(r, Signed(other_mission, 2)), UplinkRejection::kWrongMission);
  EXPECT_EQ(ReadText(state_path()), state);
  // Number 2 is still free for the genuine message.
  EXPECT_TRUE(r.Accept(Signed(keys_, 2), "msg"));
}

TEST_F(UplinkReceiverTest, AnInvalidPayloadIsRejectedBeforeItsNumberIsSpent) {
  UplinkReceiver r = Open();
  const auto refuse = [](const UplinkMessage&) -> Status { return Fail("goals[0].priority: bad"); };
  auto m = r.Accept(Signed(keys_, 1), "msg", refuse);
  ASSERT_FALSE(m);
  EXPECT_EQ(m.error().reason, UplinkRejection::kInvalidPayload);
  EXPECT_NE(m.error().message.find("msg: payload: goals[0].priority"), std::string::npos);
  EXPECT_FALSE(fs::exists(state_path()));
  EXPECT_TRUE(r.Accept(Signed(keys_, 1), "msg", [](const UplinkMessage&) { return Ok(); }));
}

TEST_F(UplinkReceiverTest, TheWindowIsOnDiskBeforeTheMessageIsHandedOver) {
  UplinkReceiver r = Open();
  const std::string msg = Signed(keys_, 7);
  std::string state_when_checked;
  // The payload check runs just before the window is saved: the state still lacks 7 then.
  ASSERT_TRUE(r.Accept(msg, "msg", [&](const UplinkMessage&) {
    state_when_checked = fs::exists(state_path()) ? ReadText(state_path()) : "";
    return Ok();
  }));
  EXPECT_EQ(state_when_checked, "");
  // When Accept returns, before the caller acts, the state on disk already holds 7.
  EXPECT_NE(ReadText(state_path()).find("highest_accepted: 7\n"), std::string::npos);
}

TEST_F(UplinkReceiverTest, ACrashRightAfterAcceptingNeverLetsTheMessageBeAcceptedAgain) {
  const std::string msg = Signed(keys_, 4);
  {
    UplinkReceiver r = Open();
    ASSERT_TRUE(r.Accept(msg, "msg"));
    // The crash: the receiver is gone before the command took effect.
  }
  UplinkReceiver restarted = Open();
  EXPECT_EQ(restarted.highest_accepted(), 4u);
  EXPECT_EQ(RejectionOf(restarted, msg), UplinkRejection::kReplayed);
  EXPECT_TRUE(restarted.Accept(Signed(keys_, 5), "msg"));
}

TEST_F(UplinkReceiverTest, AnUnsavableWindowIsNotActedOnAndItsNumberIsSpent) {
  auto r = UplinkReceiver::Open(keys_.public_key, "field-demo",
                                (dir_ / "no-such-folder" / "window.state").string());
  ASSERT_TRUE(r);
  const std::string msg = Signed(keys_, 1);
  auto m = r->Accept(msg, "msg");
  ASSERT_FALSE(m);
  EXPECT_EQ(m.error().reason, UplinkRejection::kStateNotSaved);
  EXPECT_EQ(r->Accept(msg, "msg").error().reason, UplinkRejection::kReplayed);
}

TEST_F(UplinkReceiverTest, RemembersTheLastSixtyFourNumbersAcrossRestarts) {
  std::vector<std::string> sent;
  {
    UplinkReceiver r = Open();
    for (std::uint64_t seq = 1; seq <= 100; ++seq) {
      sent.push_back(Signed(keys_, seq));
      ASSERT_TRUE(r.Accept(sent.back(), "msg"));
    }
  }
  UplinkReceiver r = Open();
  for (std::uint64_t seq = 1; seq <= 100; ++seq) {
    auto m = r.Accept(sent[seq - 1], "msg");
    ASSERT_FALSE(m) << seq;
    EXPECT_EQ(m.error().reason, seq > 100 - UplinkReceiver::kRecentAccepted
                                    ? UplinkRejection::kReplayed
                                    : UplinkRejection::kBelowWindow)
        << seq;
  }
}

TEST_F(UplinkReceiverTest, ACorruptStateIsAnErrorNotAFreshWindow) {
  {
    UplinkReceiver r = Open();
    ASSERT_TRUE(r.Accept(Signed(keys_, 9), "msg"));
  }
  const std::string good = ReadText(state_path());
  const auto open_with = [&](const std::string& text) {
    std::ofstream(state_path(), std::ios::binary | std::ios::trunc) << text;
    return UplinkReceiver::Open(keys_.public_key, "field-demo", state_path());
  };
  std::string edited = good;
  edited.replace(edited.find("highest_accepted: 9"), 19, "highest_accepted: 1");
  for (const std::string& bad : {std::string(), good.substr(0, good.size() / 2), edited,
                                 std::string("garbage\n"), good + "x"}) {
    auto r = open_with(bad);
    ASSERT_FALSE(r) << "opened a corrupt state: " << bad;
    EXPECT_NE(r.error().message.find(state_path()), std::string::npos) << r.error().message;
  }
  // Another key's window is not this key's.
  open_with(good);
  auto other = UplinkReceiver::Open(SeededKeys(2).public_key, "field-demo", state_path());
  ASSERT_FALSE(other);
  EXPECT_NE(other.error().message.find("key"), std::string::npos) << other.error().message;
  auto other_mission = UplinkReceiver::Open(keys_.public_key, "titan-huygens", state_path());
  EXPECT_FALSE(other_mission);
  // A folder where the state file should be.
  fs::remove(state_path());
  fs::create_directories(state_path());
  EXPECT_FALSE(UplinkReceiver::Open(keys_.public_key, "field-demo", state_path()));
}

TEST_F(UplinkReceiverTest, RejectsAWindowOutOfRange) {
  UplinkReceiverOptions options;
  options.sequence_window = 0;
  auto r = UplinkReceiver::Open(keys_.public_key, "field-demo", state_path(), options);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("uplink.sequence_window"), std::string::npos);
}

TEST_F(UplinkReceiverTest, NoneOfAThousandTamperedOrReplayedCopiesIsAccepted) {
  // The target: 100 % of forged or replayed messages rejected. A run of genuine messages, each
  // followed by seeded tamperings of it and replays of earlier ones; only the genuine ones pass.
  UplinkReceiver r = Open();
  std::mt19937_64 rng(4242);
  std::vector<std::string> accepted;
  int rejected = 0;
  for (std::uint64_t seq = 1; seq <= 50; ++seq) {
    const std::string genuine = Signed(keys_, seq, 10.0 * seq);
    for (int i = 0; i < 10; ++i) {
      std::string bytes = genuine;
      bytes[rng() % bytes.size()] ^= static_cast<char>(1u << (rng() % 8));
      ASSERT_FALSE(r.Accept(bytes, "tampered")) << "seq " << seq << " copy " << i;
      ++rejected;
    }
    ASSERT_TRUE(r.Accept(genuine, "genuine"));
    accepted.push_back(genuine);
    for (int i = 0; i < 10; ++i) {
      ASSERT_FALSE(r.Accept(accepted[rng() % accepted.size()], "replayed"));
      ++rejected;
    }
  }
  EXPECT_EQ(rejected, 1000);
  EXPECT_EQ(r.highest_accepted(), 50u);
}

}  // namespace
}  // namespace aeroasis
