#include "aeroasis/uplink/keys.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "aeroasis/core/atomic_file.hpp"
#include "sodium.hpp"
#include "text_fields.hpp"

namespace aeroasis {

namespace fs = std::filesystem;
using namespace uplink_internal;

static_assert(kUplinkPublicKeyBytes == crypto_sign_PUBLICKEYBYTES);
static_assert(kUplinkSecretKeyBytes == crypto_sign_SECRETKEYBYTES);
static_assert(kUplinkKeySeedBytes == crypto_sign_SEEDBYTES);

namespace {

constexpr const char* kPublicMagic = "aeroasis-uplink-public-key";
constexpr const char* kSecretMagic = "aeroasis-uplink-secret-key";
constexpr std::uint64_t kKeyFormatVersion = 1;
// A key file is four short lines.
constexpr std::size_t kMaxKeyFileBytes = 4096;

Result<UplinkKeyPair> PairOf(const std::string& mission,
                             const std::array<unsigned char, kUplinkPublicKeyBytes>& pk,
                             const std::array<unsigned char, kUplinkSecretKeyBytes>& sk) {
  UplinkKeyPair pair;
  pair.public_key.mission = mission;
  pair.public_key.bytes = pk;
  pair.secret_key = UplinkSecretKey(mission, sk);
  return pair;
}

Status CheckMission(const std::string& mission) {
  if (!IsMissionId(mission)) {
    return tl::unexpected(FieldError("uplink key", "mission",
                                     "a mission id of 1 to 64 letters, digits, '.', '_', '-'",
                                     mission));
  }
  return Ok();
}

// The header shared by both key files: format line, mission, key id; then the key line.
struct KeyFileHead {
  std::string mission;
  std::string key_id;
};
Result<KeyFileHead> ReadHead(FieldReader& in, const char* magic) {
  auto version = in.Magic(magic);
  if (!version) return tl::unexpected(version.error());
  if (*version != kKeyFormatVersion) {
    return tl::unexpected(FieldError(in.source(), "format version",
                                     fmt::format("{}", kKeyFormatVersion),
                                     fmt::format("{}", *version)));
  }
  KeyFileHead head;
  auto mission = in.Field("mission");
  if (!mission) return tl::unexpected(mission.error());
  auto id = ParseMissionId(*mission, in.source(), "mission");
  if (!id) return tl::unexpected(id.error());
  head.mission = *id;
  auto key_id = in.Field("key");
  if (!key_id) return tl::unexpected(key_id.error());
  std::array<unsigned char, kUplinkKeyIdBytes> id_bytes{};
  if (auto s = ParseHex(*key_id, in.source(), "key", id_bytes.data(), id_bytes.size()); !s) {
    return tl::unexpected(s.error());
  }
  head.key_id = std::string(*key_id);
  return head;
}

Status ExpectEnd(const FieldReader& in) {
  if (!in.rest().empty()) {
    return tl::unexpected(FieldError(in.source(), "end of file", "nothing more", in.rest()));
  }
  return Ok();
}

// Creates `path` with `mode` (never wider, whatever the umask) and writes `text`; refuses an
// existing file.
Status WriteNewFile(const fs::path& path, const std::string& text, mode_t mode) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) {
    if (errno == EEXIST) {
      return Fail(fmt::format("{}: already exists; not replaced (move it away to make a new key)",
                              path.string()));
    }
    return Fail(fmt::format("{}: cannot create: {}", path.string(), std::strerror(errno)));
  }
  std::size_t written = 0;
  bool ok = ::fchmod(fd, mode) == 0;
  while (ok && written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    ok = n > 0;
    if (ok) written += static_cast<std::size_t>(n);
  }
  ok = ok && ::fsync(fd) == 0;
  const std::string reason = std::strerror(errno);
  ok = (::close(fd) == 0) && ok;
  if (!ok) {
    ::unlink(path.c_str());
    return Fail(fmt::format("{}: cannot write: {}", path.string(), reason));
  }
  return Ok();
}

}  // namespace

std::string UplinkPublicKey::KeyId() const {
  std::array<unsigned char, kUplinkKeyIdBytes> id{};
  Blake2b(bytes.data(), bytes.size(), id.data(), id.size());
  return ToHex(id.data(), id.size());
}

UplinkSecretKey::UplinkSecretKey(std::string mission,
                                 const std::array<unsigned char, kUplinkSecretKeyBytes>& b)
    : mission_(std::move(mission)), bytes_(b) {}
UplinkSecretKey::UplinkSecretKey(const UplinkSecretKey& other) = default;
UplinkSecretKey& UplinkSecretKey::operator=(const UplinkSecretKey& other) = default;
UplinkSecretKey::~UplinkSecretKey() { sodium_memzero(bytes_.data(), bytes_.size()); }

UplinkPublicKey UplinkSecretKey::Public() const {
  UplinkPublicKey pk;
  pk.mission = mission_;
  // libsodium's Ed25519 secret key is the seed followed by the public key.
  crypto_sign_ed25519_sk_to_pk(pk.bytes.data(), bytes_.data());
  return pk;
}

Result<UplinkKeyPair> GenerateUplinkKeys(const std::string& mission) {
  if (auto s = InitSodium(); !s) return tl::unexpected(s.error());
  if (auto s = CheckMission(mission); !s) return tl::unexpected(s.error());
  std::array<unsigned char, kUplinkPublicKeyBytes> pk{};
  std::array<unsigned char, kUplinkSecretKeyBytes> sk{};
  if (crypto_sign_keypair(pk.data(), sk.data()) != 0)
    return Fail("libsodium: key generation failed");
  auto pair = PairOf(mission, pk, sk);
  sodium_memzero(sk.data(), sk.size());
  return pair;
}

Result<UplinkKeyPair> UplinkKeysFromSeed(
    const std::string& mission, const std::array<unsigned char, kUplinkKeySeedBytes>& seed) {
  if (auto s = InitSodium(); !s) return tl::unexpected(s.error());
  if (auto s = CheckMission(mission); !s) return tl::unexpected(s.error());
  std::array<unsigned char, kUplinkPublicKeyBytes> pk{};
  std::array<unsigned char, kUplinkSecretKeyBytes> sk{};
  if (crypto_sign_seed_keypair(pk.data(), sk.data(), seed.data()) != 0) {
    return Fail("libsodium: key generation failed");
  }
  auto pair = PairOf(mission, pk, sk);
  sodium_memzero(sk.data(), sk.size());
  return pair;
}

std::string FormatPublicKey(const UplinkPublicKey& key) {
  return fmt::format("{} {}\nmission: {}\nkey: {}\npublic_key: {}\n", kPublicMagic,
                     kKeyFormatVersion, key.mission, key.KeyId(),
                     ToHex(key.bytes.data(), key.bytes.size()));
}

std::string FormatSecretKey(const UplinkSecretKey& key) {
  return fmt::format("{} {}\nmission: {}\nkey: {}\nsecret_key: {}\n", kSecretMagic,
                     kKeyFormatVersion, key.mission(), key.Public().KeyId(),
                     ToHex(key.bytes().data(), key.bytes().size()));
}

Result<UplinkPublicKey> ParsePublicKey(std::string_view text, const std::string& source) {
  FieldReader in(text, source);
  auto head = ReadHead(in, kPublicMagic);
  if (!head) return tl::unexpected(head.error());
  auto hex = in.Field("public_key");
  if (!hex) return tl::unexpected(hex.error());
  UplinkPublicKey key;
  key.mission = head->mission;
  if (auto s = ParseHex(*hex, source, "public_key", key.bytes.data(), key.bytes.size()); !s) {
    return tl::unexpected(s.error());
  }
  if (auto s = ExpectEnd(in); !s) return tl::unexpected(s.error());
  if (key.KeyId() != head->key_id) {
    return tl::unexpected(FieldError(
        source, "key", fmt::format("{} (the id of public_key)", key.KeyId()), head->key_id));
  }
  return key;
}

Result<UplinkSecretKey> ParseSecretKey(std::string_view text, const std::string& source) {
  if (auto s = InitSodium(); !s) return tl::unexpected(s.error());
  FieldReader in(text, source);
  auto head = ReadHead(in, kSecretMagic);
  if (!head) return tl::unexpected(head.error());
  auto hex = in.Field("secret_key");
  if (!hex) return tl::unexpected(hex.error());
  std::array<unsigned char, kUplinkSecretKeyBytes> bytes{};
  if (auto s = ParseHex(*hex, source, "secret_key", bytes.data(), bytes.size()); !s) {
    // The error must not echo the secret: name the field only.
    return Fail(
        fmt::format("{}: secret_key: expected {} lowercase hex digits", source, 2 * bytes.size()));
  }
  if (auto s = ExpectEnd(in); !s) return tl::unexpected(s.error());
  UplinkSecretKey key(head->mission, bytes);
  sodium_memzero(bytes.data(), bytes.size());
  // The stored public half must be the one the seed gives: a damaged key would sign messages
  // that no spacecraft accepts.
  std::array<unsigned char, kUplinkPublicKeyBytes> derived{};
  std::array<unsigned char, kUplinkSecretKeyBytes> from_seed{};
  crypto_sign_seed_keypair(derived.data(), from_seed.data(), key.bytes().data());
  const bool consistent =
      sodium_memcmp(from_seed.data(), key.bytes().data(), from_seed.size()) == 0;
  sodium_memzero(from_seed.data(), from_seed.size());
  if (!consistent) {
    return Fail(
        fmt::format("{}: secret_key: expected a seed followed by its own public key, got "
                    "a damaged key",
                    source));
  }
  if (key.Public().KeyId() != head->key_id) {
    return tl::unexpected(FieldError(source, "key",
                                     fmt::format("{} (the id of secret_key)", key.Public().KeyId()),
                                     head->key_id));
  }
  return key;
}

Status WriteUplinkKeys(const UplinkKeyPair& keys, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Fail(fmt::format("{}: cannot create the folder: {}", dir, ec.message()));
  const fs::path secret = fs::path(dir) / kUplinkSecretKeyFile;
  const fs::path pub = fs::path(dir) / kUplinkPublicKeyFile;
  for (const fs::path& p : {secret, pub}) {
    if (fs::exists(fs::symlink_status(p, ec))) {
      return Fail(fmt::format("{}: already exists; not replaced (move it away to make a new key)",
                              p.string()));
    }
  }
  if (auto s = WriteNewFile(secret, FormatSecretKey(keys.secret_key), 0600); !s) return s;
  if (auto s = WriteNewFile(pub, FormatPublicKey(keys.public_key), 0644); !s) {
    ::unlink(secret.c_str());  // half a pair is no pair: the next keygen starts clean
    return s;
  }
  return SyncDirectory(dir);
}

Result<UplinkPublicKey> LoadPublicKey(const std::string& path) {
  auto text = ReadBoundedFile(path, kMaxKeyFileBytes);
  if (!text) return tl::unexpected(text.error());
  return ParsePublicKey(*text, path);
}

Result<UplinkSecretKey> LoadSecretKey(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && (st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    return Fail(
        fmt::format("{}: permissions: expected 0600 (the secret key readable by its owner "
                    "only), got {:04o}",
                    path, st.st_mode & 07777));
  }
  auto text = ReadBoundedFile(path, kMaxKeyFileBytes);
  if (!text) return tl::unexpected(text.error());
  auto key = ParseSecretKey(*text, path);
  sodium_memzero(text->data(), text->size());
  return key;
}

}  // namespace aeroasis
