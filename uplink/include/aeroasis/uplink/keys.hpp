#pragma once
// The ground's Ed25519 signing key pair. The secret key stays on the ground and signs every
// uplinked message; the spacecraft holds only the public key and verifies with it. Both files
// name the mission they serve, and a short key id (BLAKE2b of the public key) that every message
// carries, so a message signed with another key is told apart from a forged one.
//
// Files (text, one field a line, lowercase hex):
//   aeroasis-uplink-public-key 1        aeroasis-uplink-secret-key 1
//   mission: <id>                       mission: <id>
//   key: <16 hex: key id>               key: <16 hex>
//   public_key: <64 hex>                secret_key: <128 hex: libsodium's seed || public key>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

constexpr std::size_t kUplinkPublicKeyBytes = 32;
constexpr std::size_t kUplinkSecretKeyBytes = 64;
constexpr std::size_t kUplinkKeySeedBytes = 32;
constexpr std::size_t kUplinkKeyIdBytes = 8;

struct UplinkPublicKey {
  std::string mission;
  std::array<unsigned char, kUplinkPublicKeyBytes> bytes{};
  // 16 lowercase hex digits: the first bytes of the BLAKE2b-256 of `bytes`.
  std::string KeyId() const;
};

// The secret half; its bytes are wiped when it goes out of scope.
class UplinkSecretKey {
 public:
  UplinkSecretKey() = default;
  UplinkSecretKey(std::string mission, const std::array<unsigned char, kUplinkSecretKeyBytes>& b);
  UplinkSecretKey(const UplinkSecretKey& other);
  UplinkSecretKey& operator=(const UplinkSecretKey& other);
  ~UplinkSecretKey();

  const std::string& mission() const { return mission_; }
  const std::array<unsigned char, kUplinkSecretKeyBytes>& bytes() const { return bytes_; }
  UplinkPublicKey Public() const;

 private:
  std::string mission_;
  std::array<unsigned char, kUplinkSecretKeyBytes> bytes_{};
};

struct UplinkKeyPair {
  UplinkPublicKey public_key;
  UplinkSecretKey secret_key;
};

// A fresh pair from the operating system's random source (a key from a guessable seed is no key).
// Errors: libsodium cannot start; `mission` is not a mission id.
Result<UplinkKeyPair> GenerateUplinkKeys(const std::string& mission);
// The pair a 32-byte seed gives, always the same: for tests and reproducible fixtures only.
Result<UplinkKeyPair> UplinkKeysFromSeed(
    const std::string& mission, const std::array<unsigned char, kUplinkKeySeedBytes>& seed);

std::string FormatPublicKey(const UplinkPublicKey& key);
std::string FormatSecretKey(const UplinkSecretKey& key);
// Every error names `source` and the field. A secret key whose public half or key id does not
// match its secret bytes is an error.
Result<UplinkPublicKey> ParsePublicKey(std::string_view text, const std::string& source);
Result<UplinkSecretKey> ParseSecretKey(std::string_view text, const std::string& source);

// Writes DIR/uplink.pub (0644) and DIR/uplink.key (0600, created so -- never readable by others,
// not even for a moment); refuses to replace either if it exists (a key lost is a mission's
// uplink lost). DIR is created when missing.
Status WriteUplinkKeys(const UplinkKeyPair& keys, const std::string& dir);
Result<UplinkPublicKey> LoadPublicKey(const std::string& path);
// Also refuses a key file that its group or others may read or write.
Result<UplinkSecretKey> LoadSecretKey(const std::string& path);

inline constexpr const char* kUplinkPublicKeyFile = "uplink.pub";
inline constexpr const char* kUplinkSecretKeyFile = "uplink.key";

}  // namespace aeroasis
