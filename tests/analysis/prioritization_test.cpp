// Prioritization (the redundancy discount, bad data, value bands of the products of one image),
// summaries, and site selection from located matches.
#include "aeroasis/analysis/prioritization.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "aeroasis/analysis/site_selection.hpp"

namespace aeroasis {
namespace {

SignatureSet TwoSignatures() {
  constexpr const char* kYaml = R"(format_version: 1
signatures:
  - name: dune
    description: d
    science_value: 0.8
    model: {kind: gaussian, features: [{name: grey_mean, center: 0.3, scale: 0.1}]}
  - name: crater
    description: c
    science_value: 1.0
    model: {kind: gaussian, features: [{name: grey_mean, center: 0.7, scale: 0.1}]}
  - name: edge
    description: fill
    science_value: 0
    artefact: true
    model: {kind: gaussian, features: [{name: nodata_fraction, center: 0.5, scale: 0.1}]}
)";
  return ParseSignatures(kYaml, "test.yaml").value();
}

// An analysis whose best science signature is `best` with `score`.
ImageAnalysis Matched(int best, double score, double novelty = 0.2) {
  ImageAnalysis a;
  a.matches.scores = {0.0, 0.0, 0.0};
  a.matches.scores[static_cast<std::size_t>(best)] = score;
  a.matches.best = best;
  a.matches.best_score = score;
  a.best_science = best;
  a.best_science_score = score;
  a.novelty = novelty;
  return a;
}

GeoPoint At(double north_m, double east_m) {
  const LocalFrame frame(GeoPoint{34.6, -117.38, 800});
  return frame.ToGeo(Eigen::Vector3d(east_m, north_m, 0));
}

ImageRecord Record(const std::string& id, std::optional<GeoPoint> where) {
  ImageRecord r;
  r.id = id;
  r.bytes = 100000;
  r.width_px = 1024;
  r.height_px = 768;
  r.location = where;
  return r;
}

TEST(Prioritizer, TenthImageOfTheSameDuneFieldIsWorthLessThanTheFirst) {
  const SignatureSet set = TwoSignatures();
  Prioritizer p(set, Ellipsoid::Wgs84());
  std::vector<double> values;
  for (int i = 0; i < 10; ++i) {
    const auto products =
        p.Queue(Record("dune" + std::to_string(i), At(20.0 * i, 0)), Matched(0, 0.9), nullptr);
    values.push_back(products.front().product.value);
  }
  for (int i = 1; i < 10; ++i) EXPECT_LT(values[i], values[i - 1]) << i;
  // Geometric discount: the tenth is redundancy_factor^9 of the first.
  EXPECT_NEAR(values[9] / values[0], std::pow(PrioritizationOptions{}.redundancy_factor, 9), 1e-9);
  // A crater there, or a dune field far away, is not redundant with them.
  EXPECT_NEAR(p.ScienceValue(Matched(1, 0.9), At(0, 0)),
              Prioritizer(set, Ellipsoid::Wgs84()).ScienceValue(Matched(1, 0.9), At(0, 0)), 1e-12);
  EXPECT_NEAR(p.ScienceValue(Matched(0, 0.9), At(50000, 0)), values[0], 1e-12);
  // Once the queued ones are sent and forgotten, the next dune image is worth the full value.
  for (int i = 0; i < 10; ++i) p.Forget("dune" + std::to_string(i));
  EXPECT_EQ(p.queued_count(), 0u);
  EXPECT_NEAR(p.ScienceValue(Matched(0, 0.9), At(0, 0)), values[0], 1e-12);
}

TEST(Prioritizer, WithoutLocationsEverySameSignatureImageIsRedundant) {
  const SignatureSet set = TwoSignatures();
  Prioritizer p(set, Ellipsoid::Wgs84());
  const double first =
      p.Queue(Record("a", std::nullopt), Matched(0, 0.9), nullptr)[0].product.value;
  const double second =
      p.Queue(Record("b", std::nullopt), Matched(0, 0.9), nullptr)[0].product.value;
  EXPECT_LT(second, first);
  // A weak match is not "the same dune field": it is not discounted and does not discount.
  EXPECT_EQ(p.RedundantCount(Matched(0, 0.3), std::nullopt), 0);
}

TEST(Prioritizer, ValueFollowsMatchScienceValueAndNovelty) {
  const SignatureSet set = TwoSignatures();
  const Prioritizer p(set, Ellipsoid::Wgs84());
  // Crater (science 1.0) beats dune (0.8) at equal score; novelty adds.
  EXPECT_GT(p.ScienceValue(Matched(1, 0.9), std::nullopt),
            p.ScienceValue(Matched(0, 0.9), std::nullopt));
  EXPECT_GT(p.ScienceValue(Matched(0, 0.9, 0.9), std::nullopt),
            p.ScienceValue(Matched(0, 0.9, 0.1), std::nullopt));
  const PrioritizationOptions o;
  EXPECT_NEAR(p.ScienceValue(Matched(0, 0.5, 0.4), std::nullopt),
              (1 - o.novelty_weight) * 0.5 * 0.8 + o.novelty_weight * 0.4, 1e-12);
}

TEST(Prioritizer, BadDataIsWorthNothingAndGetsNoPreviews) {
  const SignatureSet set = TwoSignatures();
  Prioritizer p(set, Ellipsoid::Wgs84());
  ImageAnalysis a = Matched(1, 0.95, 0.9);
  a.bad_data = true;
  const auto products = p.Queue(Record("bad", std::nullopt), a, nullptr);
  ASSERT_EQ(products.size(), 1u);
  EXPECT_EQ(products[0].product.value, 0.0);
  EXPECT_NE(products[0].product.provenance.find("bad data"), std::string::npos);
}

TEST(Prioritizer, PreviewsAreSmallAndGoFirst) {
  const SignatureSet set = TwoSignatures();
  Prioritizer p(set, Ellipsoid::Wgs84());
  Image img;
  img.width = 640;
  img.height = 480;
  img.channels = 1;
  img.pixels.assign(640 * 480, 100);
  const auto products = p.Queue(Record("img", std::nullopt), Matched(1, 0.8), &img);
  ASSERT_EQ(products.size(), 3u);
  const DataProduct& full = products[0].product;
  const DataProduct& reduced = products[1].product;
  const DataProduct& thumb = products[2].product;
  EXPECT_EQ(full.kind, ProductKind::kImage);
  EXPECT_EQ(reduced.kind, ProductKind::kReducedImage);
  EXPECT_EQ(thumb.kind, ProductKind::kThumbnail);
  EXPECT_GT(thumb.value, reduced.value);
  EXPECT_GT(reduced.value, full.value);
  EXPECT_LT(thumb.bytes, reduced.bytes);
  EXPECT_LT(reduced.bytes, full.bytes);
  ASSERT_TRUE(thumb.id != full.id && products[2].image);
  EXPECT_LE(std::max(products[2].image->width, products[2].image->height), 64);
  EXPECT_EQ(products[2].image->pixels[0], 100);
}

// A preview's pixel is the rounded mean of its f x f block of the frame (f the smallest whole
// factor that fits the side), for every band; the rows and columns past the last whole block
// are dropped.
TEST(Prioritizer, DownscaleAveragesWholeBlocks) {
  for (const int channels : {1, 3}) {
    Image image{203, 117, channels, {}};
    image.pixels.resize(static_cast<std::size_t>(image.width) * image.height * channels);
    for (std::size_t i = 0; i < image.pixels.size(); ++i) {
      image.pixels[i] = static_cast<std::uint8_t>((i * 2654435761U) >> 24);
    }
    for (const int max_side : {300, 100, 64, 25}) {
      const Image out = Downscale(image, max_side);
      const int f = (image.width + max_side - 1) / max_side;
      ASSERT_EQ(out.width, image.width / f) << max_side;
      ASSERT_EQ(out.height, image.height / f) << max_side;
      ASSERT_EQ(out.channels, channels);
      for (int y = 0; y < out.height; ++y) {
        for (int x = 0; x < out.width; ++x) {
          for (int c = 0; c < channels; ++c) {
            int sum = 0;
            for (int dy = 0; dy < f; ++dy) {
              for (int dx = 0; dx < f; ++dx) sum += image.at(x * f + dx, y * f + dy, c);
            }
            ASSERT_EQ(out.at(x, y, c), (sum + f * f / 2) / (f * f))
                << max_side << " " << x << "," << y << "," << c;
          }
        }
      }
    }
  }
}

TEST(Summary, CountsAreasAndLocationsPerUnitAndGoesFirst) {
  const SignatureSet set = TwoSignatures();
  SummaryBuilder summary(set);
  SceneAnalysis scene;
  scene.image = Matched(0, 0.9);
  for (int i = 0; i < 3; ++i) {
    RegionAnalysis r;
    r.area_px = 1000;
    r.matches = Matched(i == 2 ? 1 : 0, 0.8).matches;
    r.ground = GroundFootprint{250.0, 0.5, std::nullopt, At(100.0 * i, 0)};
    scene.regions.push_back(r);
  }
  summary.AddScene("img1", scene);
  ImageAnalysis bad = Matched(0, 0.9);
  bad.bad_data = true;
  summary.AddImage("img2", bad, std::nullopt);
  EXPECT_EQ(summary.images(), 2);
  EXPECT_EQ(summary.bad_images(), 1);
  const auto& dune = summary.units()[0];
  EXPECT_EQ(dune.images, 1);
  EXPECT_EQ(dune.regions, 2);
  EXPECT_DOUBLE_EQ(dune.area_m2, 500.0);
  EXPECT_EQ(dune.locations.size(), 2u);
  EXPECT_EQ(summary.units()[1].regions, 1);
  const PlannedProduct product = summary.Product("summary-1", 12.0);
  EXPECT_EQ(product.product.kind, ProductKind::kSummary);
  EXPECT_GE(product.product.value, kSummaryValueBase);
  EXPECT_EQ(product.product.bytes, product.text.size());
  const nlohmann::json j = nlohmann::json::parse(product.text);
  EXPECT_EQ(j["images"], 2);
  EXPECT_EQ(j["units"][0]["signature"], "dune");
  EXPECT_EQ(j["units"][0]["regions"], 2);
}

TEST(SiteSelection, ClustersOfHighValueMatchesBecomeRequests) {
  const SignatureSet set = TwoSignatures();
  std::vector<GroundMatch> matches;
  // A compact crater site (3 matches within 40 m), a spread-out dune field (8 matches over
  // 700 m), a lone weak match, and an artefact match -- neither of the last two raises anything.
  for (int i = 0; i < 3; ++i) matches.push_back({At(1000 + 20.0 * i, 0), 100, 1, 0.9});
  for (int i = 0; i < 8; ++i) matches.push_back({At(-2000, 100.0 * i), 500, 0, 0.8});
  matches.push_back({At(5000, 5000), 100, 1, 0.3});
  matches.push_back({At(-5000, 0), 100, 2, 0.99});
  const std::vector<ObservationRequest> requests = SelectSites(matches, set, Ellipsoid::Wgs84());
  ASSERT_EQ(requests.size(), 2u);
  const ObservationRequest& crater = requests[0].signature == "crater" ? requests[0] : requests[1];
  const ObservationRequest& dune = requests[0].signature == "dune" ? requests[0] : requests[1];
  EXPECT_EQ(crater.support, 3);
  EXPECT_LT(SurfaceDistanceM(crater.location, At(1020, 0)), 1.0);
  EXPECT_EQ(crater.kind, SiteRequestKind::kSondeDrop);  // 1 - 0.1^3 = 0.999
  EXPECT_NEAR(crater.value, 1 - std::pow(0.1, 3), 1e-9);
  EXPECT_EQ(dune.support, 8);
  EXPECT_EQ(dune.kind, SiteRequestKind::kLowAltitudeSurvey);
  EXPECT_GT(dune.extent_m, 300);
  EXPECT_NEAR(dune.area_m2, 4000, 1e-9);
  EXPECT_GE(requests[0].value, requests[1].value);

  // One moderate match alone: a close-up image.
  const auto single = SelectSites({{At(0, 0), 100, 0, 0.8}}, set, Ellipsoid::Wgs84());
  ASSERT_EQ(single.size(), 1u);
  EXPECT_EQ(single[0].kind, SiteRequestKind::kCloseUpImage);
  EXPECT_STREQ(SiteRequestKindName(single[0].kind), "close_up_image");
}

// A mission's selection, frame by frame: matches added later link to earlier clusters, a bridge
// joins two, and the order the matches came in does not change the sites.
TEST(SiteSelection, TheSelectorGrowsClustersFrameByFrameAsTheWholeSetWouldGiveThem) {
  const SignatureSet set = TwoSignatures();
  SiteSelector selector(set, Ellipsoid::Wgs84());
  std::vector<GroundMatch> all;
  const auto add = [&](const GroundMatch& m) {
    selector.Add(m);
    all.push_back(m);
  };
  // Frame 1: two dune groups 600 m apart (further than the 150 m radius): two sites.
  for (int i = 0; i < 2; ++i) add({At(0, 50.0 * i), 0, 0, 0.8});
  for (int i = 0; i < 2; ++i) add({At(0, 650 + 50.0 * i), 0, 0, 0.8});
  std::vector<ObservationRequest> sites = selector.Select();
  ASSERT_EQ(sites.size(), 2u);
  EXPECT_EQ(sites[0].support + sites[1].support, 4);
  // Frame 2: matches between them, 120-130 m apart, bridge the gap: one site of all seven.
  for (const double east : {170.0, 300.0, 430.0, 560.0}) add({At(0, east), 0, 0, 0.8});
  sites = selector.Select();
  ASSERT_EQ(sites.size(), 1u);
  EXPECT_EQ(sites[0].support, 8);
  EXPECT_NEAR(sites[0].value, 1 - std::pow(1 - 0.8 * 0.8, 8), 1e-12);
  // Frame 3: a crater match beside the dunes is its own site (another signature), and a weak
  // dune match counts for nothing.
  add({At(10, 300), 0, 1, 0.9});
  add({At(0, 320), 0, 0, 0.3});
  sites = selector.Select();
  ASSERT_EQ(sites.size(), 2u);
  EXPECT_EQ(sites[0].signature, "dune");  // 0.9997 before the crater's 0.9
  EXPECT_EQ(sites[0].support, 8);
  EXPECT_EQ(sites[1].support, 1);
  // The same matches in the reverse order: the same sites.
  std::reverse(all.begin(), all.end());
  const std::vector<ObservationRequest> reversed = SelectSites(all, set, Ellipsoid::Wgs84());
  ASSERT_EQ(reversed.size(), sites.size());
  for (std::size_t i = 0; i < sites.size(); ++i) {
    EXPECT_EQ(reversed[i].signature, sites[i].signature);
    EXPECT_EQ(reversed[i].support, sites[i].support);
    EXPECT_NEAR(reversed[i].value, sites[i].value, 1e-12);
    EXPECT_LT(SurfaceDistanceM(reversed[i].location, sites[i].location), 1e-3);
  }
}

}  // namespace
}  // namespace aeroasis
