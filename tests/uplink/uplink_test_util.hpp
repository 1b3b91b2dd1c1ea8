#pragma once
// Fixtures for the uplink tests: seeded key pairs, signed messages and a fresh temporary folder.
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <string>

#include "aeroasis/uplink/keys.hpp"
#include "aeroasis/uplink/message.hpp"
#include "common/temp_dir.hpp"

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
  std::string state_path() const { return (dir_ / "window.state").string(); }

  testing::UniqueTempDir temp_{"uplink"};
  std::filesystem::path dir_ = temp_.path();
};

}  // namespace aeroasis::testing
