#pragma once
// The signed uplink message: what the ground sends the aerobot (goals, commands), in a small,
// versioned text envelope with an Ed25519 detached signature over every byte before it.
//
//   aeroasis-uplink 1                    format and version
//   mission: field-demo                  the mission (spacecraft) it is for
//   key: 0123456789abcdef                id of the signing key (see keys.hpp)
//   sequence: 3                          anti-replay sequence number, >= 1
//   effective_at_s: 120                  mission seconds at which it takes effect
//   kind: goals                          what the payload is (UplinkPayloadKind)
//   payload_bytes: 241                   the payload's exact length
//                                        an empty line ends the header
//   <payload: payload_bytes bytes>
//   digest: <64 hex: BLAKE2b-256 of every byte before this line>
//   signature: <128 hex: Ed25519 over every byte before this line>
//
// Every field has one spelling (lowercase hex, digits without sign or leading zero), so a message
// has exactly one encoding. The digest only tells a message damaged or edited after signing
// (kTampered) from one never signed by the ground's key (kForged); the signature decides.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/uplink/keys.hpp"

namespace aeroasis {

constexpr std::uint64_t kUplinkFormatVersion = 1;
// A message larger than this is refused unread: bounded work for a parser of outside data.
constexpr std::size_t kMaxUplinkMessageBytes = 1 << 20;

// What a message carries. The uplink checks only that the payload is authentic; the module that
// owns a kind parses it (goals: planning's goal file).
enum class UplinkPayloadKind {
  kGoals,          // a goal file (planning/goal.hpp): goals added as the ground's
  kWithdrawGoals,  // "withdraw:" a list of {id, reason}: ground goals taken back
};
const char* UplinkPayloadKindName(UplinkPayloadKind kind);  // "goals", "withdraw"
std::optional<UplinkPayloadKind> UplinkPayloadKindFromName(std::string_view name);

struct UplinkMessage {
  std::string mission;
  std::uint64_t sequence = 0;
  MissionTime effective_at_s = 0;
  UplinkPayloadKind kind = UplinkPayloadKind::kGoals;
  std::string payload;
};

// Why a message was refused. Each value has one meaning; nothing a refused message says is used.
enum class UplinkRejection {
  kMalformed,           // not a message of this format: truncated, a field missing or mis-spelt
  kUnsupportedVersion,  // the format line names a version this software does not read
  kWrongKey,            // signed with a key other than the ground's key held on board
  kTampered,            // the content does not match its digest: damaged or edited after signing
  kForged,              // the signature does not verify with the ground's key
  kWrongMission,        // authentic, but for another mission
  kReplayed,            // authentic, its sequence number was already accepted
  kBelowWindow,         // authentic, its sequence number is at or below the last accepted one
  kAheadOfWindow,       // authentic, its sequence number is further ahead than the window allows
  kInvalidPayload,      // authentic and in the window, but its payload does not parse or validate
  kStateNotSaved,       // accepted, but the window could not be persisted: not acted on
};
const char* UplinkRejectionName(UplinkRejection rejection);  // "forged", "replayed", ...

struct UplinkRejected {
  UplinkRejection reason = UplinkRejection::kMalformed;
  std::string message;  // names the message (its source) and the field or the check
};

template <class T>
using UplinkResult = tl::expected<T, UplinkRejected>;

// The message's bytes, signed. Errors: the key is for another mission than the message; a field
// out of range (sequence 0, a negative or non-finite time, a payload over the size limit).
Result<std::string> SignUplinkMessage(const UplinkMessage& message, const UplinkSecretKey& key);

// A message file's bytes: a regular file of at most kMaxUplinkMessageBytes. Errors name the path.
Result<std::string> ReadUplinkMessageFile(const std::string& path);

// Reads the envelope without checking the signature: for scheduling a message by its time only.
// Nothing read here may be acted on before VerifyUplinkMessage (or UplinkReceiver) passes it.
UplinkResult<UplinkMessage> ParseUplinkEnvelope(std::string_view bytes, const std::string& source);

// The stateless checks, in order: format, version, key id, digest, signature, mission. No
// sequence window: UplinkReceiver adds that.
UplinkResult<UplinkMessage> VerifyUplinkMessage(std::string_view bytes, const std::string& source,
                                                const UplinkPublicKey& key,
                                                const std::string& mission);

}  // namespace aeroasis
