#pragma once
// Fixtures for the product-store tests: a fresh temporary folder per test and small products.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "aeroasis/data/product_store.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis::testing {

class StoreTest : public ::testing::Test {
 protected:
  std::string store_dir() const { return (dir_ / "store").string(); }

  testing::UniqueTempDir temp_{"data"};
  std::filesystem::path dir_ = temp_.path();
};

inline DataProduct MakeProduct(const std::string& id, double value, double created_s,
                               ProductKind kind = ProductKind::kImage) {
  DataProduct p;
  p.id = id;
  p.kind = kind;
  p.value = value;
  p.created_s = created_s;
  p.provenance = "test";
  return p;
}

// A payload of `bytes` bytes whose content depends on `seed`.
inline std::string MakePayload(std::size_t bytes, unsigned seed = 1) {
  std::string payload(bytes, '\0');
  for (std::size_t i = 0; i < bytes; ++i) {
    payload[i] = static_cast<char>((i * 131u + seed * 7919u + (i >> 8)) & 0xff);
  }
  return payload;
}

// Overwrites one byte of a file in place (same size), as a bit flip on the medium would.
inline void FlipByte(const std::string& path, std::size_t offset) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(offset));
  char c = 0;
  f.get(c);
  f.seekp(static_cast<std::streamoff>(offset));
  f.put(static_cast<char>(c ^ 0x5a));
}

}  // namespace aeroasis::testing
