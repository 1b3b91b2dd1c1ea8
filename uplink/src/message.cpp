#include "aeroasis/uplink/message.hpp"

#include <fmt/format.h>
#include <sodium.h>

#include <array>
#include <cmath>
#include <limits>

#include "envelope.hpp"
#include "sodium.hpp"
#include "text_fields.hpp"

namespace aeroasis {

using namespace uplink_internal;

namespace {

constexpr const char* kMagic = "aeroasis-uplink";
constexpr std::uint64_t kMaxSequence = std::numeric_limits<std::int64_t>::max();

UplinkResult<Envelope> Reject(UplinkRejection reason, std::string message) {
  return tl::unexpected(UplinkRejected{reason, std::move(message)});
}
UplinkResult<Envelope> Malformed(const Error& e) {
  return Reject(UplinkRejection::kMalformed, e.message);
}

}  // namespace

const char* UplinkPayloadKindName(UplinkPayloadKind kind) {
  switch (kind) {
    case UplinkPayloadKind::kGoals:
      return "goals";
    case UplinkPayloadKind::kWithdrawGoals:
      return "withdraw";
  }
  return "unknown";
}

std::optional<UplinkPayloadKind> UplinkPayloadKindFromName(std::string_view name) {
  for (UplinkPayloadKind k : {UplinkPayloadKind::kGoals, UplinkPayloadKind::kWithdrawGoals}) {
    if (name == UplinkPayloadKindName(k)) return k;
  }
  return std::nullopt;
}

const char* UplinkRejectionName(UplinkRejection rejection) {
  switch (rejection) {
    case UplinkRejection::kMalformed:
      return "malformed";
    case UplinkRejection::kUnsupportedVersion:
      return "unsupported version";
    case UplinkRejection::kWrongKey:
      return "wrong key";
    case UplinkRejection::kTampered:
      return "tampered";
    case UplinkRejection::kForged:
      return "forged";
    case UplinkRejection::kWrongMission:
      return "wrong mission";
    case UplinkRejection::kReplayed:
      return "replayed";
    case UplinkRejection::kBelowWindow:
      return "below window";
    case UplinkRejection::kAheadOfWindow:
      return "ahead of window";
    case UplinkRejection::kInvalidPayload:
      return "invalid payload";
    case UplinkRejection::kStateNotSaved:
      return "state not saved";
  }
  return "unknown";
}

namespace uplink_internal {

UplinkResult<Envelope> ParseEnvelope(std::string_view bytes, const std::string& source) {
  if (bytes.size() > kMaxUplinkMessageBytes) {
    return Reject(UplinkRejection::kMalformed,
                  fmt::format("{}: size: expected at most {} bytes, got {}", source,
                              kMaxUplinkMessageBytes, bytes.size()));
  }
  FieldReader in(bytes, source);
  auto version = in.Magic(kMagic);
  if (!version) return Malformed(version.error());
  if (*version != kUplinkFormatVersion) {
    return Reject(UplinkRejection::kUnsupportedVersion,
                  fmt::format("{}: format version: expected {}, got {}", source,
                              kUplinkFormatVersion, *version));
  }
  Envelope e;
  auto mission = in.Field("mission");
  if (!mission) return Malformed(mission.error());
  auto mission_id = ParseMissionId(*mission, source, "mission");
  if (!mission_id) return Malformed(mission_id.error());
  e.message.mission = *mission_id;
  auto key = in.Field("key");
  if (!key) return Malformed(key.error());
  std::array<unsigned char, kUplinkKeyIdBytes> key_id{};
  if (auto s = ParseHex(*key, source, "key", key_id.data(), key_id.size()); !s) {
    return Malformed(s.error());
  }
  e.key_id = std::string(*key);
  auto sequence = in.Field("sequence");
  if (!sequence) return Malformed(sequence.error());
  auto seq = ParseCount(*sequence, source, "sequence", 1, kMaxSequence);
  if (!seq) return Malformed(seq.error());
  e.message.sequence = *seq;
  auto at = in.Field("effective_at_s");
  if (!at) return Malformed(at.error());
  auto at_s = ParseSeconds(*at, source, "effective_at_s");
  if (!at_s) return Malformed(at_s.error());
  e.message.effective_at_s = *at_s;
  auto kind = in.Field("kind");
  if (!kind) return Malformed(kind.error());
  auto k = UplinkPayloadKindFromName(*kind);
  if (!k) return Malformed(FieldError(source, "kind", "goals or withdraw", *kind));
  e.message.kind = *k;
  auto length = in.Field("payload_bytes");
  if (!length) return Malformed(length.error());
  auto n = ParseCount(*length, source, "payload_bytes", 0, kMaxUplinkMessageBytes);
  if (!n) return Malformed(n.error());
  if (auto s = in.BlankLine(); !s) return Malformed(s.error());
  if (in.rest().size() < *n) {
    return Reject(UplinkRejection::kMalformed,
                  fmt::format("{}: payload: expected {} bytes (payload_bytes), got {}: truncated",
                              source, *n, in.rest().size()));
  }
  e.message.payload = std::string(in.rest().substr(0, *n));
  in.Skip(*n);
  e.digested_bytes = in.pos();
  auto digest = in.Field("digest");
  if (!digest) return Malformed(digest.error());
  if (auto s = ParseHex(*digest, source, "digest", e.digest.data(), e.digest.size()); !s) {
    return Malformed(s.error());
  }
  e.signed_bytes = in.pos();
  auto signature = in.Field("signature");
  if (!signature) return Malformed(signature.error());
  if (auto s = ParseHex(*signature, source, "signature", e.signature.data(), e.signature.size());
      !s) {
    return Malformed(s.error());
  }
  if (!in.rest().empty()) {
    return Malformed(
        FieldError(source, "end of message", "nothing after the signature line", in.rest()));
  }
  return e;
}

}  // namespace uplink_internal

Result<std::string> SignUplinkMessage(const UplinkMessage& message, const UplinkSecretKey& key) {
  if (auto s = InitSodium(); !s) return tl::unexpected(s.error());
  if (message.mission != key.mission()) {
    return Fail(fmt::format("uplink message: mission: expected {} (the key's), got {}",
                            key.mission(), message.mission));
  }
  if (message.sequence < 1 || message.sequence > kMaxSequence) {
    return Fail(fmt::format("uplink message: sequence: expected an integer in [1, {}], got {}",
                            kMaxSequence, message.sequence));
  }
  if (!(message.effective_at_s >= 0 && message.effective_at_s <= kMaxMissionSeconds)) {
    return Fail(
        fmt::format("uplink message: effective_at_s: expected mission seconds in [0, {:g}], "
                    "got {}",
                    kMaxMissionSeconds, message.effective_at_s));
  }
  std::string text = fmt::format(
      "{} {}\nmission: {}\nkey: {}\nsequence: {}\neffective_at_s: {}\nkind: {}\npayload_bytes: "
      "{}\n\n",
      kMagic, kUplinkFormatVersion, message.mission, key.Public().KeyId(), message.sequence,
      FormatSeconds(message.effective_at_s), UplinkPayloadKindName(message.kind),
      message.payload.size());
  text += message.payload;
  // The digest and signature lines that follow.
  constexpr std::size_t kTrailerBytes = sizeof("digest: \n") - 1 + 2 * kUplinkDigestBytes +
                                        sizeof("signature: \n") - 1 + 2 * crypto_sign_BYTES;
  if (text.size() + kTrailerBytes > kMaxUplinkMessageBytes) {
    return Fail(fmt::format(
        "uplink message: payload: expected a message of at most {} bytes, this one would be {}",
        kMaxUplinkMessageBytes, text.size() + kTrailerBytes));
  }
  std::array<unsigned char, kUplinkDigestBytes> digest{};
  Blake2b(text.data(), text.size(), digest.data(), digest.size());
  text += fmt::format("digest: {}\n", ToHex(digest.data(), digest.size()));
  std::array<unsigned char, crypto_sign_BYTES> signature{};
  crypto_sign_detached(signature.data(), nullptr,
                       reinterpret_cast<const unsigned char*>(text.data()), text.size(),
                       key.bytes().data());
  text += fmt::format("signature: {}\n", ToHex(signature.data(), signature.size()));
  return text;
}

Result<std::string> ReadUplinkMessageFile(const std::string& path) {
  return ReadBoundedFile(path, kMaxUplinkMessageBytes);
}

UplinkResult<UplinkMessage> ParseUplinkEnvelope(std::string_view bytes, const std::string& source) {
  auto e = ParseEnvelope(bytes, source);
  if (!e) return tl::unexpected(e.error());
  return std::move(e->message);
}

UplinkResult<UplinkMessage> VerifyUplinkMessage(std::string_view bytes, const std::string& source,
                                                const UplinkPublicKey& key,
                                                const std::string& mission) {
  if (auto s = InitSodium(); !s) {
    // A message that cannot be verified is treated as one that does not verify.
    return tl::unexpected(UplinkRejected{UplinkRejection::kForged, s.error().message});
  }
  auto e = ParseEnvelope(bytes, source);
  if (!e) return tl::unexpected(e.error());
  const auto reject = [&](UplinkRejection reason, std::string why) {
    return tl::unexpected(UplinkRejected{reason, fmt::format("{}: {}", source, why)});
  };
  if (e->key_id != key.KeyId()) {
    return reject(UplinkRejection::kWrongKey,
                  fmt::format("key: expected {} (the ground's key on board), got {}", key.KeyId(),
                              e->key_id));
  }
  std::array<unsigned char, kUplinkDigestBytes> digest{};
  Blake2b(bytes.data(), e->digested_bytes, digest.data(), digest.size());
  if (sodium_memcmp(digest.data(), e->digest.data(), digest.size()) != 0) {
    return reject(UplinkRejection::kTampered,
                  "digest: the content does not match its digest (damaged or edited after "
                  "signing)");
  }
  if (crypto_sign_verify_detached(e->signature.data(),
                                  reinterpret_cast<const unsigned char*>(bytes.data()),
                                  e->signed_bytes, key.bytes.data()) != 0) {
    return reject(UplinkRejection::kForged,
                  "signature: does not verify with the ground's key (forged)");
  }
  if (e->message.mission != mission) {
    return reject(UplinkRejection::kWrongMission,
                  fmt::format("mission: expected {}, got {}", mission, e->message.mission));
  }
  return std::move(e->message);
}

}  // namespace aeroasis
