#pragma once
// Fixtures for the product-store tests: a fresh temporary folder per test and small products.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "aeroasis/data/product_store.hpp"

namespace aeroasis::testing {

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("aeroasis_data_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string store_dir() const { return (dir_ / "store").string(); }

  std::filesystem::path dir_;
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
