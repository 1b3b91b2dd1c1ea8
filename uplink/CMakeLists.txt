# Ed25519 signatures, BLAKE2b digests and key generation come from libsodium (Debian's
# libsodium-dev); it is found with pkg-config because Debian ships no CMake package for it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(sodium REQUIRED IMPORTED_TARGET libsodium)
aeroasis_module(uplink
  PUBLIC_DEPS aeroasis::core
  PRIVATE_DEPS PkgConfig::sodium fmt::fmt)
