#include "sodium.hpp"

#include <sodium.h>

#include <algorithm>
#include <cassert>

namespace aeroasis::uplink_internal {

Status InitSodium() {
  // sodium_init is safe to call from several threads and more than once; < 0 is failure.
  static const int rc = sodium_init();
  if (rc < 0) return Fail("libsodium: cannot initialise (no random source?)");
  return Ok();
}

void Blake2b(const void* data, std::size_t data_size, unsigned char* out, std::size_t size) {
  assert(size <= crypto_generichash_BYTES);
  unsigned char digest[crypto_generichash_BYTES];
  crypto_generichash(digest, sizeof digest, static_cast<const unsigned char*>(data), data_size,
                     nullptr, 0);
  std::copy(digest, digest + size, out);
}

}  // namespace aeroasis::uplink_internal
