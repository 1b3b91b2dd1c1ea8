#pragma once
#include "aeroasis/core/result.hpp"

namespace aeroasis::uplink_internal {

// libsodium's one-time initialisation (thread-safe; idempotent). Every entry point that uses the
// library calls it first.
Status InitSodium();

// The first `size` bytes of the BLAKE2b-256 digest of `data`.
void Blake2b(const void* data, std::size_t data_size, unsigned char* out, std::size_t size);

}  // namespace aeroasis::uplink_internal
