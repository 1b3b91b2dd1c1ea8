#pragma once
// The onboard end of `aeroasis fly --uplink DIR`: the signed messages in DIR (every regular file
// whose name does not start with '.') arrive at their effective mission times. Each is verified by
// the uplink's receiver -- signature, mission, the anti-replay window, saved before it acts -- and
// its payload is parsed by the module that owns it (planning's goal file and withdrawals) before
// its sequence number is spent. A rejected message changes nothing.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/planning/goal.hpp"
#include "aeroasis/uplink/keys.hpp"
#include "aeroasis/uplink/message.hpp"
#include "aeroasis/uplink/receiver.hpp"

namespace aeroasis {

struct UplinkSettings {
  std::string dir;             // the messages
  UplinkPublicKey ground_key;  // the ground's public key, held on board
  UplinkReceiverOptions receiver;
  // The sequence window's state; empty: OUT/uplink_window.state. Kept outside OUT, it carries on
  // from one flight to the next, as the aerobot's own would.
  std::string state_path;
};

// An uplinked payload as the aerobot acts on it: a goal file of ground goals only (planning's goal
// file), or a list of withdrawals. Errors name `source` and the field. The ground checks a
// payload with it before signing.
struct UplinkPayload {
  std::vector<ObservationGoal> goals;
  std::vector<GoalWithdrawal> withdrawals;
};
Result<UplinkPayload> ParseUplinkPayload(UplinkPayloadKind kind, const std::string& text,
                                         const std::string& source);

// One message handled: accepted (its goals or withdrawals to apply now) or rejected.
struct UplinkDelivery {
  std::string file;
  std::optional<UplinkRejected> rejected;  // set: nothing below is, and nothing changes
  std::uint64_t sequence = 0;
  UplinkPayloadKind kind = UplinkPayloadKind::kGoals;
  MissionTime effective_at_s = 0;
  std::vector<ObservationGoal> goals;
  std::vector<GoalWithdrawal> withdrawals;
};

class UplinkInbox {
 public:
  // Errors: DIR is not a folder that can be listed; the window state at `state_path` is corrupt or
  // another mission's or key's.
  static Result<UplinkInbox> Open(const UplinkSettings& settings, const std::string& mission,
                                  const std::string& state_path);

  // Every message due by `now`, in order of effective time, then sequence number, then file name
  // (an unreadable or malformed file is due at once: its time cannot be trusted).
  std::vector<UplinkDelivery> TakeDue(MissionTime now);

  std::size_t waiting() const { return waiting_.size() - next_; }
  const UplinkReceiver& receiver() const { return receiver_; }

 private:
  struct Waiting {
    MissionTime at_s = 0;
    std::uint64_t sequence = 0;
    std::string file;  // the path, as events name it
    std::string bytes;
    std::optional<UplinkRejected> unreadable;
  };
  UplinkInbox(UplinkReceiver receiver, std::vector<Waiting> waiting)
      : receiver_(std::move(receiver)), waiting_(std::move(waiting)) {}

  UplinkReceiver receiver_;
  std::vector<Waiting> waiting_;  // in delivery order
  std::size_t next_ = 0;
};

}  // namespace aeroasis
