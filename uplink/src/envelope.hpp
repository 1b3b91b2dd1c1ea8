#pragma once
// The parsed envelope of a message, with where its digest and signature begin (message.hpp
// describes the format).
#include <array>
#include <cstddef>
#include <string>
#include <string_view>

#include "aeroasis/uplink/message.hpp"

namespace aeroasis::uplink_internal {

constexpr std::size_t kUplinkDigestBytes = 32;
constexpr std::size_t kUplinkSignatureBytes = 64;

struct Envelope {
  UplinkMessage message;
  std::string key_id;
  std::array<unsigned char, kUplinkDigestBytes> digest{};
  std::array<unsigned char, kUplinkSignatureBytes> signature{};
  std::size_t digested_bytes = 0;  // the digest covers bytes [0, digested_bytes)
  std::size_t signed_bytes = 0;    // the signature covers bytes [0, signed_bytes)
};

// Errors are kMalformed or kUnsupportedVersion.
UplinkResult<Envelope> ParseEnvelope(std::string_view bytes, const std::string& source);

}  // namespace aeroasis::uplink_internal
