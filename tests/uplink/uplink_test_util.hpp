#pragma once
// Fixtures for the uplink tests: seeded key pairs, signed messages and a fresh temporary folder.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <string>

#include "aeroasis/uplink/keys.hpp"
#include "aeroasis/uplink/message.hpp"

namespace aeroasis::testing {

inline UplinkKeyPair SeededKeys(unsigned char seed, const std::string& mission = "field-demo") {
  std::array<unsigned char, kUplinkKeySeedBytes> bytes{};
  bytes.fill(seed);
  auto keys = UplinkKeysFromSeed(mission, bytes);
  EXPECT_TRUE(keys) << keys.error().message;
  return *keys;
}

inline constexpr const char* kOneGoal =
    "goals:\n  - {id: uplinked-1, lat_deg: 34.6, lon_deg: -117.38, priority: 5}\n";

inline std::string Signed(const UplinkKeyPair& keys, std::uint64_t sequence,
                          double effective_at_s = 10, std::string payload = kOneGoal,
                          UplinkPayloadKind kind = UplinkPayloadKind::kGoals) {
  UplinkMessage m;
  m.mission = keys.secret_key.mission();
  m.sequence = sequence;
  m.effective_at_s = effective_at_s;
  m.kind = kind;
  m.payload = std::move(payload);
  auto bytes = SignUplinkMessage(m, keys.secret_key);
  EXPECT_TRUE(bytes) << bytes.error().message;
  return *bytes;
}

class UplinkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("aeroasis_uplink_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string state_path() const { return (dir_ / "window.state").string(); }

  std::filesystem::path dir_;
};

}  // namespace aeroasis::testing
