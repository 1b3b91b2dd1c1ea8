#pragma once
// The onboard end of the uplink: verifies each message (message.hpp) and keeps the anti-replay
// sequence window, as CCSDS SDLS does: a message is accepted only if its sequence number is
// greater than the last accepted one and at most `sequence_window` ahead of it. The window is
// persisted atomically (temp file, fsync, rename, fsync of the folder) BEFORE Accept returns the
// message, so a crash at any moment after a message was accepted can never make it be accepted
// again -- at worst it is lost, and the ground resends it with a new number.
//
// State file (text; the check line is the BLAKE2b-256 of every byte before it):
//   aeroasis-uplink-window 1
//   mission: <id>
//   key: <16 hex>
//   highest_accepted: <n>           0: nothing accepted yet
//   recent_accepted: <n,n,...|->    the last accepted numbers (at most kRecentAccepted), ascending
//   check: <64 hex>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/uplink/keys.hpp"
#include "aeroasis/uplink/message.hpp"

namespace aeroasis {

struct UplinkReceiverOptions {
  // Range, unit and description: Parameters() (receiver.cpp).
  std::uint64_t sequence_window = 64;

  static const ParameterTable<UplinkReceiverOptions>& Parameters();
  Status Validate(std::string_view source = "uplink") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

class UplinkReceiver {
 public:
  // How many accepted numbers the state remembers, to tell a replay from a stale number.
  static constexpr std::size_t kRecentAccepted = 64;

  // `state_path` absent: a fresh window (nothing accepted). Present: read and checked; a corrupt
  // state, or one for another mission or key, is an error -- never a fresh window, which would
  // accept every old message again.
  static Result<UplinkReceiver> Open(UplinkPublicKey key, std::string mission,
                                     std::string state_path, UplinkReceiverOptions options = {});

  // Checks a message -- format, key, digest, signature, mission, then the window; then
  // `validate_payload` (the payload's owner parses it; nullptr: no check) -- persists the new
  // window, and only then returns the message for the caller to act on. Nothing changes on a
  // rejection, except kStateNotSaved: its number counts as spent (never acted on twice).
  using PayloadCheck = std::function<Status(const UplinkMessage&)>;
  UplinkResult<UplinkMessage> Accept(std::string_view bytes, const std::string& source,
                                     const PayloadCheck& validate_payload = nullptr);

  std::uint64_t highest_accepted() const { return highest_accepted_; }
  const std::string& state_path() const { return state_path_; }
  const UplinkReceiverOptions& options() const { return options_; }

 private:
  UplinkReceiver(UplinkPublicKey key, std::string mission, std::string state_path,
                 UplinkReceiverOptions options)
      : key_(std::move(key)),
        mission_(std::move(mission)),
        state_path_(std::move(state_path)),
        options_(options) {}
  Status Load(std::string_view text);
  std::string FormatState(std::uint64_t highest, const std::vector<std::uint64_t>& recent) const;

  UplinkPublicKey key_;
  std::string mission_;
  std::string state_path_;
  UplinkReceiverOptions options_;
  std::uint64_t highest_accepted_ = 0;
  std::vector<std::uint64_t> recent_accepted_;  // ascending, the last is highest_accepted_
};

}  // namespace aeroasis
