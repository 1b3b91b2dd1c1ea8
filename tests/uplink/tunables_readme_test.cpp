#include "aeroasis/uplink/receiver.hpp"
#include "common/readme_tunables.hpp"

namespace aeroasis {
namespace {

TEST(Readme, ListsTheReceiversDeclaredTunables) {
  testing::ExpectReadmeListsTunables("uplink", UplinkReceiverOptions::Parameters().List("uplink"));
}

}  // namespace
}  // namespace aeroasis
