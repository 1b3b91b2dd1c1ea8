#include "aeroasis/uplink/ground.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/config_reader.hpp"
#include "aeroasis/uplink/keys.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

Result<std::string> ReadPayload(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return Fail(fmt::format("{}: expected a file", path));
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) return Fail(fmt::format("{}: cannot read", path));
  return text.str();
}

}  // namespace

Result<UplinkPayloadKind> UplinkPayloadKindOfFile(const std::string& text,
                                                  const std::string& path) {
  auto doc = ConfigDocument::Parse(text, path);
  if (!doc) return tl::unexpected(doc.error());
  const bool goals = doc->Root().Has("goals"), withdraw = doc->Root().Has("withdraw");
  if (goals == withdraw) {
    return Fail(fmt::format("{}: expected a goal file (goals:) or a withdrawal (withdraw:), got {}",
                            path, goals ? "both" : "neither"));
  }
  return goals ? UplinkPayloadKind::kGoals : UplinkPayloadKind::kWithdrawGoals;
}

Result<SignedUplinkMessage> SignUplinkPayloadFile(const UplinkSignRequest& request,
                                                  const UplinkPayloadCheck& check) {
  auto key = LoadSecretKey(request.key_path);
  if (!key) return tl::unexpected(key.error());
  auto payload = ReadPayload(request.payload_path);
  if (!payload) return tl::unexpected(payload.error());
  auto kind = request.kind ? Result<UplinkPayloadKind>(*request.kind)
                           : UplinkPayloadKindOfFile(*payload, request.payload_path);
  if (!kind) return tl::unexpected(kind.error());
  if (auto s = check(*kind, *payload, request.payload_path); !s) return tl::unexpected(s.error());
  std::error_code ec;
  if (fs::exists(fs::symlink_status(request.out_path, ec))) {
    return Fail(fmt::format("{}: --out: already exists; not replaced", request.out_path));
  }
  SignedUplinkMessage signed_message;
  UplinkMessage& message = signed_message.message;
  message.mission = key->mission();
  message.sequence = request.sequence;
  message.effective_at_s = request.effective_at_s;
  message.kind = *kind;
  message.payload = std::move(*payload);
  auto bytes = SignUplinkMessage(message, *key);
  if (!bytes) return Fail(fmt::format("{}: {}", request.payload_path, bytes.error().message));
  signed_message.key_id = key->Public().KeyId();
  signed_message.bytes = std::move(*bytes);
  return signed_message;
}

Status WriteUplinkMessageFile(const std::string& path, const std::string& bytes) {
  if (const fs::path parent = fs::path(path).parent_path(); !parent.empty()) {
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (ec) {
      return Fail(
          fmt::format("{}: --out: cannot create the folder: {}", parent.string(), ec.message()));
    }
  }
  return WriteFileAtomically(path, bytes);
}

}  // namespace aeroasis
