// `aeroasis uplink`: the ground's side of the authenticated uplink (uplink/).
//   uplink keygen --mission ID --out DIR        DIR/uplink.key (0600) and DIR/uplink.pub
//   uplink sign --key K --seq N [--at S] [--kind goals|withdraw] FILE --out MSG
//   uplink verify --key PUB MSG...               checks signature and mission (no window)
// `sign` checks the payload as the aerobot will (a goal file, or a withdrawal) before signing,
// so a bad file is refused on the ground, naming the file and the field.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/config_reader.hpp"
#include "aeroasis/planning/goal.hpp"
#include "aeroasis/uplink/keys.hpp"
#include "aeroasis/uplink/message.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

namespace fs = std::filesystem;

struct KeygenArgs {
  std::string mission;
  std::string out_dir;
};

struct SignArgs {
  std::string key_path;
  std::string sequence;      // text, so that "-1" is our error rather than 2^64-1
  std::string effective_at;  // mission seconds, text for the same reason
  std::string kind;          // empty: from the file
  std::string payload_path;
  std::string out_path;
};

struct VerifyArgs {
  std::string key_path;
  std::vector<std::string> messages;
};

Result<std::uint64_t> ParseSequence(const std::string& text) {
  constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  std::uint64_t value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end || value < 1 || value > kMax) {
    return Fail(fmt::format("--seq: expected a whole number from 1 to {}, got \"{}\"", kMax, text));
  }
  return value;
}

Result<double> ParseEffectiveAt(const std::string& text) {
  constexpr double kMaxS = 1e9;
  double value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(value) || value < 0 ||
      value > kMaxS) {
    return Fail(
        fmt::format("--at: expected mission seconds from 0 to {:g}, got \"{}\"", kMaxS, text));
  }
  return value;
}

Result<std::string> ReadPayload(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return Fail(fmt::format("{}: expected a file", path));
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) return Fail(fmt::format("{}: cannot read", path));
  return text.str();
}

// The kind a payload file is: from --kind, or from its top-level key.
Result<UplinkPayloadKind> KindOf(const std::string& given, const std::string& text,
                                 const std::string& path) {
  if (!given.empty()) {
    auto kind = UplinkPayloadKindFromName(given);
    if (!kind) return Fail(fmt::format("--kind: expected goals or withdraw, got \"{}\"", given));
    return *kind;
  }
  auto doc = ConfigDocument::Parse(text, path);
  if (!doc) return tl::unexpected(doc.error());
  const bool goals = doc->Root().Has("goals"), withdraw = doc->Root().Has("withdraw");
  if (goals == withdraw) {
    return Fail(fmt::format("{}: expected a goal file (goals:) or a withdrawal (withdraw:), got {}",
                            path, goals ? "both" : "neither"));
  }
  return goals ? UplinkPayloadKind::kGoals : UplinkPayloadKind::kWithdrawGoals;
}

// The payload checked as the aerobot will check it.
Status CheckPayload(UplinkPayloadKind kind, const std::string& text, const std::string& path) {
  if (kind == UplinkPayloadKind::kWithdrawGoals) {
    auto withdrawals = ParseGoalWithdrawals(text, path);
    if (!withdrawals) return tl::unexpected(withdrawals.error());
    return Ok();
  }
  auto goals = ParseGoalFile(text, path);
  if (!goals) return tl::unexpected(goals.error());
  for (const ObservationGoal& g : *goals) {
    if (g.origin != GoalOrigin::kGround) {
      return Fail(fmt::format("{}: goal '{}': origin: expected ground, got onboard", path, g.id));
    }
  }
  return Ok();
}

int RunKeygen(const KeygenArgs& args) {
  auto keys = GenerateUplinkKeys(args.mission);
  if (!keys) {
    spdlog::error("--mission: {}", keys.error().message);
    return 2;
  }
  if (auto s = WriteUplinkKeys(*keys, args.out_dir); !s) {
    spdlog::error("{}", s.error().message);
    return 2;
  }
  spdlog::info("uplink key {} for mission {}: secret {} (keep it on the ground), public {}",
               keys->public_key.KeyId(), args.mission,
               (fs::path(args.out_dir) / kUplinkSecretKeyFile).string(),
               (fs::path(args.out_dir) / kUplinkPublicKeyFile).string());
  return 0;
}

int RunSign(const SignArgs& args) {
  auto sequence = ParseSequence(args.sequence);
  if (!sequence) {
    spdlog::error("{}", sequence.error().message);
    return 2;
  }
  auto at = args.effective_at.empty() ? Result<double>(0.0) : ParseEffectiveAt(args.effective_at);
  if (!at) {
    spdlog::error("{}", at.error().message);
    return 2;
  }
  auto key = LoadSecretKey(args.key_path);
  if (!key) {
    spdlog::error("{}", key.error().message);
    return 2;
  }
  auto payload = ReadPayload(args.payload_path);
  if (!payload) {
    spdlog::error("{}", payload.error().message);
    return 2;
  }
  auto kind = KindOf(args.kind, *payload, args.payload_path);
  if (!kind) {
    spdlog::error("{}", kind.error().message);
    return 2;
  }
  if (auto s = CheckPayload(*kind, *payload, args.payload_path); !s) {
    spdlog::error("{}", s.error().message);
    return 2;
  }
  std::error_code ec;
  if (fs::exists(fs::symlink_status(args.out_path, ec))) {
    // A signed message already sent may be the only record of what the aerobot was told.
    spdlog::error("{}: --out: already exists; not replaced", args.out_path);
    return 2;
  }
  UplinkMessage message;
  message.mission = key->mission();
  message.sequence = *sequence;
  message.effective_at_s = *at;
  message.kind = *kind;
  message.payload = std::move(*payload);
  auto bytes = SignUplinkMessage(message, *key);
  if (!bytes) {
    spdlog::error("{}: {}", args.payload_path, bytes.error().message);
    return 2;
  }
  if (const fs::path parent = fs::path(args.out_path).parent_path(); !parent.empty()) {
    fs::create_directories(parent, ec);
    if (ec) {
      spdlog::error("{}: --out: cannot create the folder: {}", parent.string(), ec.message());
      return 1;
    }
  }
  if (auto s = WriteFileAtomically(args.out_path, *bytes); !s) {
    spdlog::error("{}", s.error().message);
    return 1;
  }
  spdlog::info("signed {} ({}) for mission {}: sequence {}, effective at {} s, key {} -> {}",
               args.payload_path, UplinkPayloadKindName(message.kind), message.mission,
               message.sequence, message.effective_at_s, key->Public().KeyId(), args.out_path);
  return 0;
}

int RunVerify(const VerifyArgs& args) {
  auto key = LoadPublicKey(args.key_path);
  if (!key) {
    spdlog::error("{}", key.error().message);
    return 2;
  }
  int code = 0;
  for (const std::string& path : args.messages) {
    auto bytes = ReadUplinkMessageFile(path);
    if (!bytes) {
      spdlog::error("{}", bytes.error().message);
      code = 1;
      continue;
    }
    auto m = VerifyUplinkMessage(*bytes, path, *key, key->mission);
    if (!m) {
      spdlog::error("rejected ({}): {}", UplinkRejectionName(m.error().reason), m.error().message);
      code = 1;
      continue;
    }
    spdlog::info("{}: authentic: mission {}, sequence {}, effective at {} s, {} ({} bytes)", path,
                 m->mission, m->sequence, m->effective_at_s, UplinkPayloadKindName(m->kind),
                 m->payload.size());
  }
  return code;
}

}  // namespace

void RegisterUplinkCommand(CLI::App& app) {
  CLI::App* uplink = app.add_subcommand(
      "uplink", "The ground's side of the authenticated uplink: keys, signed messages");
  uplink->require_subcommand(1);

  auto keygen = std::make_shared<KeygenArgs>();
  CLI::App* k = uplink->add_subcommand(
      "keygen", "Make the ground's Ed25519 key pair: DIR/uplink.key (0600) and DIR/uplink.pub");
  k->add_option("--mission", keygen->mission, "the mission the key signs for (the scenario name)")
      ->required();
  k->add_option("--out", keygen->out_dir, "folder for the key files (never replaced)")->required();
  k->callback([keygen] { SetExitCode(RunKeygen(*keygen)); });

  auto sign = std::make_shared<SignArgs>();
  CLI::App* s = uplink->add_subcommand(
      "sign", "Sign a goal file or a withdrawal as an uplink message for `fly --uplink`");
  s->add_option("--key", sign->key_path, "the ground's secret key (uplink.key)")->required();
  s->add_option("--seq", sign->sequence,
                "sequence number, greater than every one sent before (anti-replay)")
      ->required();
  s->add_option("--at", sign->effective_at,
                "mission seconds at which it takes effect on board (default 0)");
  s->add_option("--kind", sign->kind, "goals or withdraw (default: from the file's top key)");
  s->add_option("FILE", sign->payload_path, "the goal file (goals:) or withdrawal (withdraw:)")
      ->required();
  s->add_option("--out", sign->out_path, "the message file to write (never replaced)")->required();
  s->callback([sign] { SetExitCode(RunSign(*sign)); });

  auto verify = std::make_shared<VerifyArgs>();
  CLI::App* v = uplink->add_subcommand(
      "verify", "Check uplink messages against the ground's public key (no sequence window)");
  v->add_option("--key", verify->key_path, "the ground's public key (uplink.pub)")->required();
  v->add_option("MSG", verify->messages, "message files")->required();
  v->callback([verify] { SetExitCode(RunVerify(*verify)); });
}

}  // namespace aeroasis::apps
