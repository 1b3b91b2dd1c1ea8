#include "aeroasis/data/product_store.hpp"
#include "common/readme_tunables.hpp"

namespace aeroasis {
namespace {

TEST(Readme, ListsTheStoresDeclaredTunables) {
  testing::ExpectReadmeListsTunables("data", ProductStoreOptions::Parameters().List("store"));
}

TEST(ProductStoreOptions, ACapacityOfNothingIsRefusedAndNoneMeansNoLimit) {
  ProductStoreOptions o;
  EXPECT_TRUE(o.Validate());
  o.capacity_bytes = 0;
  const Status s = o.Validate();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "store.capacity_bytes: expected >= 1 bytes, got 0");
  o.capacity_bytes = 1;
  EXPECT_TRUE(o.Validate());
  o.busy_timeout_ms = -1;
  EXPECT_FALSE(o.Validate());
}

}  // namespace
}  // namespace aeroasis
