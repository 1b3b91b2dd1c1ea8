#include "aeroasis/uplink/receiver.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sodium.h>

#include <algorithm>
#include <filesystem>

#include "aeroasis/core/atomic_file.hpp"
#include "envelope.hpp"
#include "sodium.hpp"
#include "text_fields.hpp"

namespace aeroasis {

namespace fs = std::filesystem;
using namespace uplink_internal;

namespace {

constexpr const char* kStateMagic = "aeroasis-uplink-window";
constexpr std::uint64_t kStateFormatVersion = 1;
constexpr std::size_t kMaxStateBytes = 64 * 1024;

}  // namespace

const ParameterTable<UplinkReceiverOptions>& UplinkReceiverOptions::Parameters() {
  static const ParameterTable<UplinkReceiverOptions> table({
      {"sequence_window", &UplinkReceiverOptions::sequence_window,
       ParameterRange::Closed(1, 1'000'000), "",
       "how far past the last accepted sequence number a message may be (lost messages make "
       "gaps)"},
  });
  return table;
}

Status UplinkReceiverOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

Result<UplinkReceiver> UplinkReceiver::Open(UplinkPublicKey key, std::string mission,
                                            std::string state_path, UplinkReceiverOptions options) {
  if (auto s = InitSodium(); !s) return tl::unexpected(s.error());
  if (auto s = options.Validate(); !s) return tl::unexpected(s.error());
  if (!IsMissionId(mission)) {
    return tl::unexpected(FieldError("uplink receiver", "mission",
                                     "a mission id of 1 to 64 letters, digits, '.', '_', '-'",
                                     mission));
  }
  UplinkReceiver receiver(std::move(key), std::move(mission), std::move(state_path), options);
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(receiver.state_path_, ec))) return receiver;
  auto text = ReadBoundedFile(receiver.state_path_, kMaxStateBytes);
  if (!text) return tl::unexpected(text.error());
  if (auto s = receiver.Load(*text); !s) return tl::unexpected(s.error());
  return receiver;
}

Status UplinkReceiver::Load(std::string_view text) {
  const std::string& source = state_path_;
  FieldReader in(text, source);
  auto version = in.Magic(kStateMagic);
  if (!version) return tl::unexpected(version.error());
  if (*version != kStateFormatVersion) {
    return tl::unexpected(FieldError(source, "format version",
                                     fmt::format("{}", kStateFormatVersion),
                                     fmt::format("{}", *version)));
  }
  auto mission = in.Field("mission");
  if (!mission) return tl::unexpected(mission.error());
  auto key = in.Field("key");
  if (!key) return tl::unexpected(key.error());
  auto highest = in.Field("highest_accepted");
  if (!highest) return tl::unexpected(highest.error());
  auto recent = in.Field("recent_accepted");
  if (!recent) return tl::unexpected(recent.error());
  const std::size_t checked_bytes = in.pos();
  auto check = in.Field("check");
  if (!check) return tl::unexpected(check.error());
  std::array<unsigned char, kUplinkDigestBytes> stored{}, actual{};
  if (auto s = ParseHex(*check, source, "check", stored.data(), stored.size()); !s) return s;
  if (!in.rest().empty()) {
    return tl::unexpected(FieldError(source, "end of file", "nothing more", in.rest()));
  }
  Blake2b(text.data(), checked_bytes, actual.data(), actual.size());
  if (sodium_memcmp(stored.data(), actual.data(), stored.size()) != 0) {
    return Fail(fmt::format("{}: check: the state does not match its check (corrupt)", source));
  }
  // Intact; now it must be this mission's and this key's window.
  if (*mission != mission_) {
    return tl::unexpected(FieldError(source, "mission", mission_, *mission));
  }
  if (*key != key_.KeyId()) {
    return tl::unexpected(FieldError(
        source, "key", fmt::format("{} (the ground's key on board)", key_.KeyId()), *key));
  }
  auto h = ParseCount(*highest, source, "highest_accepted", 0, UINT64_MAX);
  if (!h) return tl::unexpected(h.error());
  std::vector<std::uint64_t> numbers;
  if (*recent != "-") {
    std::string_view rest = *recent;
    while (true) {
      const std::size_t comma = rest.find(',');
      auto n = ParseCount(rest.substr(0, comma), source, "recent_accepted", 1, *h);
      if (!n) return tl::unexpected(n.error());
      if (!numbers.empty() && *n <= numbers.back()) {
        return tl::unexpected(FieldError(source, "recent_accepted",
                                         "ascending numbers, the last one highest_accepted",
                                         *recent));
      }
      numbers.push_back(*n);
      if (comma == std::string_view::npos) break;
      rest = rest.substr(comma + 1);
    }
  }
  const bool consistent =
      numbers.size() <= kRecentAccepted && (numbers.empty() ? *h == 0 : numbers.back() == *h);
  if (!consistent) {
    return tl::unexpected(
        FieldError(source, "recent_accepted",
                   fmt::format("at most {} ascending numbers ending with highest_accepted ({})",
                               kRecentAccepted, *h),
                   *recent));
  }
  highest_accepted_ = *h;
  recent_accepted_ = std::move(numbers);
  return Ok();
}

std::string UplinkReceiver::FormatState(std::uint64_t highest,
                                        const std::vector<std::uint64_t>& recent) const {
  std::string text =
      fmt::format("{} {}\nmission: {}\nkey: {}\nhighest_accepted: {}\nrecent_accepted: {}\n",
                  kStateMagic, kStateFormatVersion, mission_, key_.KeyId(), highest,
                  recent.empty() ? std::string("-") : fmt::format("{}", fmt::join(recent, ",")));
  std::array<unsigned char, kUplinkDigestBytes> check{};
  Blake2b(text.data(), text.size(), check.data(), check.size());
  text += fmt::format("check: {}\n", ToHex(check.data(), check.size()));
  return text;
}

UplinkResult<UplinkMessage> UplinkReceiver::Accept(std::string_view bytes,
                                                   const std::string& source,
                                                   const PayloadCheck& validate_payload) {
  auto message = VerifyUplinkMessage(bytes, source, key_, mission_);
  if (!message) return message;
  const std::uint64_t seq = message->sequence;
  const auto reject = [&](UplinkRejection reason, std::string why) {
    return tl::unexpected(UplinkRejected{reason, fmt::format("{}: sequence: {}", source, why)});
  };
  if (seq <= highest_accepted_) {
    if (std::binary_search(recent_accepted_.begin(), recent_accepted_.end(), seq)) {
      return reject(UplinkRejection::kReplayed,
                    fmt::format("{} was already accepted (replayed)", seq));
    }
    return reject(
        UplinkRejection::kBelowWindow,
        fmt::format("{} is not above the last accepted, {} (stale)", seq, highest_accepted_));
  }
  if (seq - highest_accepted_ > options_.sequence_window) {
    return reject(UplinkRejection::kAheadOfWindow,
                  fmt::format("{} is more than {} (the window) past the last accepted, {}", seq,
                              options_.sequence_window, highest_accepted_));
  }
  if (validate_payload) {
    if (auto s = validate_payload(*message); !s) {
      return tl::unexpected(
          UplinkRejected{UplinkRejection::kInvalidPayload,
                         fmt::format("{}: payload: {}", source, s.error().message)});
    }
  }
  // Persist first: once the new window is on disk, this number can never be accepted again,
  // whatever happens to the process before or while the caller acts on the message.
  std::vector<std::uint64_t> recent = recent_accepted_;
  recent.push_back(seq);
  if (recent.size() > kRecentAccepted) {
    recent.erase(recent.begin(), recent.end() - static_cast<std::ptrdiff_t>(kRecentAccepted));
  }
  const std::string parent = fs::path(state_path_).parent_path().string();
  Status saved = WriteFileAtomically(state_path_, FormatState(seq, recent));
  if (saved) saved = SyncDirectory(parent.empty() ? "." : parent);
  // Spent either way: whether the new window reached the disk is not known for certain, and
  // spending a number loses at most this message (the ground resends it with a new one), where
  // not spending it could let it be acted on twice.
  highest_accepted_ = seq;
  recent_accepted_ = std::move(recent);
  if (!saved) {
    return tl::unexpected(
        UplinkRejected{UplinkRejection::kStateNotSaved,
                       fmt::format("{}: not acted on: the sequence window cannot be saved: {}",
                                   source, saved.error().message)});
  }
  return message;
}

}  // namespace aeroasis
