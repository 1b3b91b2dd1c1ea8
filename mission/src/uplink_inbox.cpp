#include "aeroasis/mission/uplink_inbox.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <tuple>

namespace aeroasis {

namespace fs = std::filesystem;

Result<UplinkPayload> ParseUplinkPayload(UplinkPayloadKind kind, const std::string& text,
                                         const std::string& source) {
  UplinkPayload payload;
  if (kind == UplinkPayloadKind::kWithdrawGoals) {
    auto withdrawals = ParseGoalWithdrawals(text, source);
    if (!withdrawals) return tl::unexpected(withdrawals.error());
    payload.withdrawals = std::move(*withdrawals);
    return payload;
  }
  auto goals = ParseGoalFile(text, source);
  if (!goals) return tl::unexpected(goals.error());
  for (const ObservationGoal& g : *goals) {
    if (g.origin != GoalOrigin::kGround) {
      return Fail(
          fmt::format("{}: goal '{}': origin: expected ground (an uplinked goal is the ground's), "
                      "got onboard",
                      source, g.id));
    }
  }
  payload.goals = std::move(*goals);
  return payload;
}

Result<UplinkInbox> UplinkInbox::Open(const UplinkSettings& settings, const std::string& mission,
                                      const std::string& state_path) {
  std::error_code ec;
  if (!fs::is_directory(settings.dir, ec)) {
    return Fail(fmt::format("{}: --uplink: expected a folder of uplink messages", settings.dir));
  }
  auto receiver = UplinkReceiver::Open(settings.ground_key, mission, state_path, settings.receiver);
  if (!receiver) return tl::unexpected(receiver.error());
  std::vector<Waiting> waiting;
  fs::directory_iterator it(settings.dir, ec);
  if (ec) return Fail(fmt::format("{}: cannot list: {}", settings.dir, ec.message()));
  for (const fs::directory_entry& entry : it) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name[0] == '.') continue;
    Waiting w;
    w.file = entry.path().string();
    auto bytes = ReadUplinkMessageFile(w.file);
    if (!bytes) {
      w.unreadable = UplinkRejected{UplinkRejection::kMalformed, bytes.error().message};
    } else if (auto envelope = ParseUplinkEnvelope(*bytes, w.file); !envelope) {
      w.unreadable = envelope.error();
    } else {
      // Only for ordering: nothing of an unverified envelope is acted on.
      w.at_s = envelope->effective_at_s;
      w.sequence = envelope->sequence;
      w.bytes = std::move(*bytes);
    }
    waiting.push_back(std::move(w));
  }
  std::sort(waiting.begin(), waiting.end(), [](const Waiting& a, const Waiting& b) {
    return std::tie(a.at_s, a.sequence, a.file) < std::tie(b.at_s, b.sequence, b.file);
  });
  return UplinkInbox(std::move(*receiver), std::move(waiting));
}

std::vector<UplinkDelivery> UplinkInbox::TakeDue(MissionTime now) {
  std::vector<UplinkDelivery> due;
  for (; next_ < waiting_.size() && waiting_[next_].at_s <= now; ++next_) {
    Waiting& w = waiting_[next_];
    UplinkDelivery d;
    d.file = w.file;
    if (w.unreadable) {
      d.rejected = std::move(w.unreadable);
      due.push_back(std::move(d));
      continue;
    }
    // The payload is parsed inside Accept, before the window is saved: a message whose payload
    // is refused does not spend its number.
    const auto parse_payload = [&](const UplinkMessage& m) -> Status {
      auto payload = ParseUplinkPayload(m.kind, m.payload, UplinkPayloadKindName(m.kind));
      if (!payload) return tl::unexpected(payload.error());
      d.goals = std::move(payload->goals);
      d.withdrawals = std::move(payload->withdrawals);
      return Ok();
    };
    auto accepted = receiver_.Accept(w.bytes, w.file, parse_payload);
    if (!accepted) {
      d.goals.clear();
      d.withdrawals.clear();
      d.rejected = accepted.error();
    } else {
      d.sequence = accepted->sequence;
      d.kind = accepted->kind;
      d.effective_at_s = accepted->effective_at_s;
    }
    w.bytes.clear();
    due.push_back(std::move(d));
  }
  return due;
}

}  // namespace aeroasis
