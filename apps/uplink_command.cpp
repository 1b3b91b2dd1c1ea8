// `aeroasis uplink`: the ground's side of the authenticated uplink (uplink/).
//   uplink keygen --mission ID --out DIR        DIR/uplink.key (0600) and DIR/uplink.pub
//   uplink sign --key K --seq N [--at S] [--kind goals|withdraw] FILE --out MSG
//   uplink verify --key PUB MSG...               checks signature and mission (no window)
// `sign` checks the payload as the aerobot will (mission's ParseUplinkPayload) before signing
// (uplink/ground.hpp), so a bad file is refused on the ground, naming the file and the field.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "aeroasis/mission/uplink_inbox.hpp"
#include "aeroasis/uplink/ground.hpp"
#include "aeroasis/uplink/keys.hpp"
#include "aeroasis/uplink/message.hpp"
#include "cli_checks.hpp"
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
  std::uint64_t sequence = 0;
  double effective_at_s = 0;  // mission seconds
  std::string kind;           // empty: from the file
  std::string payload_path;
  std::string out_path;
};

struct VerifyArgs {
  std::string key_path;
  std::vector<std::string> messages;
};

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
  UplinkSignRequest request{args.key_path, args.sequence,     args.effective_at_s,
                            std::nullopt,  args.payload_path, args.out_path};
  if (!args.kind.empty()) {
    request.kind = UplinkPayloadKindFromName(args.kind);
    if (!request.kind) {
      spdlog::error("--kind: expected goals or withdraw, got \"{}\"", args.kind);
      return 2;
    }
  }
  auto check = [](UplinkPayloadKind kind, const std::string& text, const std::string& source) {
    return ParseUplinkPayload(kind, text, source).map([](const UplinkPayload&) {});
  };
  auto signed_message = SignUplinkPayloadFile(request, check);
  if (!signed_message) {
    spdlog::error("{}", signed_message.error().message);
    return 2;
  }
  if (auto s = WriteUplinkMessageFile(args.out_path, signed_message->bytes); !s) {
    spdlog::error("{}", s.error().message);
    return 1;
  }
  const UplinkMessage& message = signed_message->message;
  spdlog::info("signed {} ({}) for mission {}: sequence {}, effective at {} s, key {} -> {}",
               args.payload_path, UplinkPayloadKindName(message.kind), message.mission,
               message.sequence, message.effective_at_s, signed_message->key_id, args.out_path);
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
      ->check(WholeNumberIn(1, std::numeric_limits<std::int64_t>::max()))
      ->required();
  s->add_option("--at", sign->effective_at_s,
                "mission seconds at which it takes effect on board (default 0)")
      ->check(NumberIn(0, 1e9, "s"));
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
