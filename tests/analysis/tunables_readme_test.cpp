#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/prioritization.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/analysis/site_selection.hpp"
#include "aeroasis/analysis/tile_model.hpp"
#include "common/readme_tunables.hpp"

namespace aeroasis {
namespace {

TEST(Readme, ListsTheAnalysisDeclaredTunables) {
  std::vector<ParameterInfo> all = AnalyzerOptions::Parameters().List("analysis");
  AppendParameters(all, DataQualityOptions::Parameters().List("analysis.quality"));
  AppendParameters(all, NoveltyOptions::Parameters().List("analysis.novelty"));
  AppendParameters(all, PrioritizationOptions::Parameters().List("prioritization"));
  AppendParameters(all, SiteSelectionOptions::Parameters().List("site_selection"));
  AppendParameters(all, SignatureLearningOptions::Parameters().List("signature_learning"));
  AppendParameters(all, TileModelOptions::Parameters().List("tile_model"));
  testing::ExpectReadmeListsTunables("analysis", all);
}

TEST(AnalyzerOptions, ANestedValueOutOfRangeIsNamedWithItsPath) {
  AnalyzerOptions o;
  EXPECT_TRUE(o.Validate());
  o.quality.max_nodata_fraction = 1.5;
  const Status s = o.Validate("science.analysis");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message,
            "science.analysis.quality.max_nodata_fraction: expected [0, 1], got 1.5");
}

}  // namespace
}  // namespace aeroasis
