#include "aeroasis/campaign/results.hpp"
#include "aeroasis/campaign/slurm.hpp"
#include "common/readme_tunables.hpp"

namespace aeroasis::campaign {
namespace {

TEST(Readme, ListsTheCampaignsDeclaredTunables) {
  std::vector<ParameterInfo> all = BootstrapOptions::Parameters().List("bootstrap");
  AppendParameters(all, SlurmOptions::Parameters().List("slurm"));
  testing::ExpectReadmeListsTunables("campaign", all);
}

}  // namespace
}  // namespace aeroasis::campaign
