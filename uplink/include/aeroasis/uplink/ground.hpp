#pragma once
// The ground's side of the uplink: a payload file (a goal file or a withdrawal) checked as the
// aerobot will check it and signed into a message file. `aeroasis uplink sign` runs it.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/uplink/message.hpp"

namespace aeroasis {

// Parses a payload of `kind` as the aerobot will, `source` naming it in errors. The module that
// owns the kind supplies it (the uplink checks only that a payload is authentic).
using UplinkPayloadCheck = std::function<Status(UplinkPayloadKind kind, const std::string& payload,
                                                const std::string& source)>;

struct UplinkSignRequest {
  std::string key_path;  // the ground's secret key (uplink.key)
  std::uint64_t sequence = 0;
  MissionTime effective_at_s = 0;
  std::optional<UplinkPayloadKind> kind;  // none: from the file's top-level key
  std::string payload_path;
  std::string out_path;  // the message file to write; never replaced
};

struct SignedUplinkMessage {
  UplinkMessage message;
  std::string key_id;  // of the signing key
  std::string bytes;   // the message file's content
};

// The kind a payload file is from its top-level key: goals: or withdraw:, exactly one of them.
// Errors name `path`.
Result<UplinkPayloadKind> UplinkPayloadKindOfFile(const std::string& text, const std::string& path);

// Signs the request's payload file. Errors (bad input; nothing is written): the key does not load;
// the payload file cannot be read, is of neither kind or fails `check`; the message file exists
// already (a message sent may be the only record of what the aerobot was told).
Result<SignedUplinkMessage> SignUplinkPayloadFile(const UplinkSignRequest& request,
                                                  const UplinkPayloadCheck& check);

// Writes a signed message file atomically, making its folder. Errors name the path.
Status WriteUplinkMessageFile(const std::string& path, const std::string& bytes);

}  // namespace aeroasis
