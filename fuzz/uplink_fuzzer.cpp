// A signed uplink message as `aeroasis fly --uplink DIR` receives it (VerifyUplinkMessage, then
// the receiver's sequence window), the ground's key files as `fly --uplink-key` and `uplink sign
// --key` read them, and the receiver's window state as the next flight reads it back. Besides
// crashes, the harness checks authenticity: bytes that verify must be exactly what signing their
// content with the harness's key gives (Ed25519 signing is deterministic), so a second spelling
// of a signed message, or a signature that verifies over other bytes, traps.
#include <array>

#include "aeroasis/uplink/keys.hpp"
#include "aeroasis/uplink/message.hpp"
#include "aeroasis/uplink/receiver.hpp"
#include "fuzz_support.hpp"

namespace {

constexpr const char* kMission = "field-demo";

const aeroasis::UplinkKeyPair& Keys() {
  static const aeroasis::UplinkKeyPair keys = [] {
    std::array<unsigned char, aeroasis::kUplinkKeySeedBytes> seed{};
    seed.fill(7);
    auto pair = aeroasis::UplinkKeysFromSeed(kMission, seed);
    if (!pair) std::abort();  // the harness itself cannot work
    return std::move(*pair);
  }();
  return keys;
}

// A genuine message for the receiver to take after loading a fuzzed window state.
const std::string& Genuine() {
  static const std::string bytes = [] {
    aeroasis::UplinkMessage m;
    m.mission = kMission;
    m.sequence = 1;
    m.effective_at_s = 30;
    m.payload = "goals:\n  - id: g1\n    kind: image\n    priority: 5\n";
    auto signed_bytes = aeroasis::SignUplinkMessage(m, Keys().secret_key);
    if (!signed_bytes) std::abort();
    return *signed_bytes;
  }();
  return bytes;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const aeroasis::fuzz::ScratchFolder scratch("uplink");
  const std::string_view text = aeroasis::fuzz::AsText(data, size);
  if (const auto verified =
          aeroasis::VerifyUplinkMessage(text, "msg", Keys().public_key, kMission)) {
    const auto resigned = aeroasis::SignUplinkMessage(*verified, Keys().secret_key);
    if (!resigned || *resigned != text) __builtin_trap();
  }
  (void)aeroasis::ParseUplinkEnvelope(text, "msg");
  (void)aeroasis::ParsePublicKey(text, "uplink.pub");
  (void)aeroasis::ParseSecretKey(text, "uplink.key");
  const auto state = scratch.path() / "uplink_window.state";
  aeroasis::fuzz::WriteBytes(state, data, size);
  auto receiver = aeroasis::UplinkReceiver::Open(Keys().public_key, kMission, state.string());
  if (receiver) (void)receiver->Accept(Genuine(), "msg");
  return 0;
}
