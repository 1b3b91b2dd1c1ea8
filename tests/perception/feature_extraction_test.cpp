// Feature extraction: segmentation that follows terrain units, region features that separate
// them, ground location from the camera model, bad-data and blur indicators, and the whole-frame
// features on real HiRISE tiles.
#include "aeroasis/perception/feature_extraction.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "aeroasis/sim/camera.hpp"
#include "aeroasis/sim/scenario_world.hpp"
#include "aeroasis/sim/terrain.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "common/pose_at.hpp"
#include "common/shared_data.hpp"

namespace aeroasis {
namespace {

LocalFrame TestFrame() { return LocalFrame(GeoPoint{-10.0, 140.0, 0.0}, Ellipsoid::Titan()); }

struct Cell {
  TerrainUnit unit;
  float elevation_m;
  float albedo[3];  // B, G, R
};

// A 1 m grid centred on the frame origin, filled cell by cell from a function of (east, north).
Terrain BuildTerrain(int cells, const std::function<Cell(double, double)>& fill) {
  Terrain t(TestFrame(), -0.5 * cells, 0.5 * cells, 1.0, cells, cells, 3);
  for (int r = 0; r < cells; ++r) {
    for (int c = 0; c < cells; ++c) {
      const Eigen::Vector2d p = t.CellCentre(c, r);
      const Cell cell = fill(p.x(), p.y());
      t.elevation(c, r) = cell.elevation_m;
      for (int b = 0; b < 3; ++b) t.albedo(c, r, b) = cell.albedo[b];
      t.unit(c, r) = cell.unit;
    }
  }
  return t;
}

// Fine-scale albedo grain in [-1, 1], hashed from the cell so it is the same every run.
double Grain(double east, double north) {
  const auto h = Mix64(static_cast<std::uint64_t>(std::llround(east * 7.0) + 100000) * 1000003ULL +
                       static_cast<std::uint64_t>(std::llround(north * 7.0) + 100000));
  return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
}

Cell DuneCell(double e, double n) {
  // Transverse dunes: crests 24 m apart running north-north-east, 2.5 m high.
  const double phase = 2.0 * kPi * (e * 0.94 + n * 0.34) / 24.0;
  const auto a = static_cast<float>(0.45 + 0.03 * Grain(e, n));
  return {TerrainUnit::kDunes, static_cast<float>(2.5 * std::sin(phase)), {a * 0.8F, a * 0.95F, a}};
}

Cell LakeCell(double e, double n) {
  const auto a = static_cast<float>(0.12 + 0.005 * Grain(e, n));
  return {TerrainUnit::kLake, -1.0F, {a * 1.2F, a, a * 0.9F}};
}

Cell PlainsCell(double e, double n) {
  const auto a = static_cast<float>(0.35 + 0.10 * Grain(e, n));
  return {TerrainUnit::kPlains, 0.0F, {a * 0.85F, a * 0.95F, a}};
}

struct View {
  Image image;
  ImageMetadata metadata;
  Pose pose;
  CameraModel camera;
};

View Look(const Terrain& terrain, const Pose& pose, int width, int height, int channels,
          double noise, std::uint64_t seed = 7) {
  View v;
  v.pose = pose;
  v.camera = CameraModel::DownLooking(CameraSpec{width, height, 60.0, channels, noise});
  Rng rng(seed);
  v.image = RenderView(terrain, v.camera, pose, &rng);
  v.metadata.camera = CameraId::kScience;
  v.metadata.frame_name = "sim";
  v.metadata.intrinsics = v.camera.intrinsics;
  v.metadata.rotation_body_from_camera = v.camera.rotation_body_from_camera;
  v.metadata.attitude = pose.attitude;
  v.metadata.gps_position = terrain.frame().ToGeo(pose.position_enu_m);
  v.metadata.height_agl_m = pose.position_enu_m.z();  // plains at 0
  return v;
}

// The terrain unit under each pixel, by casting the pixel's ray onto the true surface.
std::vector<int> TrueUnits(const Terrain& terrain, const View& v) {
  std::vector<int> units(static_cast<std::size_t>(v.image.width) * v.image.height, -1);
  for (int y = 0; y < v.image.height; ++y) {
    for (int x = 0; x < v.image.width; ++x) {
      const Eigen::Vector3d ray = v.camera.RayEnu(v.pose, Eigen::Vector2d(x, y));
      if (const auto hit = terrain.IntersectRay(v.pose.position_enu_m, ray)) {
        units[static_cast<std::size_t>(y) * v.image.width + x] =
            static_cast<int>(terrain.UnitAt(hit->x(), hit->y()));
      }
    }
  }
  return units;
}

// Share of pixels whose region's majority unit is their own unit.
double Purity(const LabelImage& labels, const std::vector<int>& units, int region_count) {
  std::vector<std::map<int, int>> votes(static_cast<std::size_t>(region_count));
  for (std::size_t i = 0; i < units.size(); ++i) ++votes[labels.labels[i]][units[i]];
  double agree = 0;
  for (const auto& v : votes) {
    int best = 0;
    for (const auto& [unit, count] : v) best = std::max(best, count);
    agree += best;
  }
  return agree / static_cast<double>(units.size());
}

double Feature(const std::vector<double>& values, int channels, const std::string& name) {
  const std::optional<int> i = FeatureIndex(channels, name);
  EXPECT_TRUE(i.has_value()) << name;
  return i ? values[*i] : 0.0;
}

// Timings are for one core: OpenCV's own thread pool is held to one thread meanwhile.
class OneThread {
 public:
  OneThread() : previous_(cv::getNumThreads()) { cv::setNumThreads(1); }
  ~OneThread() { cv::setNumThreads(previous_); }
  OneThread(const OneThread&) = delete;
  OneThread& operator=(const OneThread&) = delete;

 private:
  int previous_;
};

FeatureExtractor MakeExtractor(const FeatureExtractionOptions& options = {}) {
  auto e = FeatureExtractor::Create(options);
  EXPECT_TRUE(e.has_value()) << (e ? "" : e.error().message);
  return std::move(*e);
}

// Dunes (west of a wavy shore), a plain, a lake beyond it, and a round lake in the dunes.
Terrain DunesPlainsLake() {
  return BuildTerrain(900, [](double e, double n) {
    const double shore = 30.0 * std::sin(n / 40.0);
    if (std::hypot(e + 60, n - 50) < 50) return LakeCell(e, n);
    if (e < shore) return DuneCell(e, n);
    return e < shore + 120 ? PlainsCell(e, n) : LakeCell(e, n);
  });
}

using testing::PoseAt;

// The region holding the most pixels of `unit`, and the share of its pixels that are that unit.
std::pair<int, double> RegionOfUnit(const FeatureExtractionResult& r, const std::vector<int>& units,
                                    TerrainUnit unit) {
  std::vector<int> hits(r.regions.size(), 0);
  for (std::size_t i = 0; i < units.size(); ++i) {
    if (units[i] == static_cast<int>(unit)) ++hits[r.labels.labels[i]];
  }
  const int best = static_cast<int>(std::max_element(hits.begin(), hits.end()) - hits.begin());
  return {best, static_cast<double>(hits[best]) / r.regions[best].area_px};
}

TEST(FeatureCatalog, NamesAreUniqueDescribedAndSizedLikeTheVectors) {
  for (const int channels : {1, 3}) {
    const std::vector<FeatureInfo>& catalog = FeatureCatalog(channels);
    const std::vector<std::string>& names = FeatureNames(channels);
    ASSERT_EQ(catalog.size(), names.size());
    std::set<std::string> unique(names.begin(), names.end());
    EXPECT_EQ(unique.size(), names.size()) << "duplicate feature names";
    for (std::size_t i = 0; i < catalog.size(); ++i) {
      EXPECT_EQ(catalog[i].name, names[i]);
      EXPECT_FALSE(catalog[i].description.empty()) << names[i];
      EXPECT_FALSE(catalog[i].unit.empty()) << names[i];
      EXPECT_EQ(FeatureIndex(channels, names[i]), static_cast<int>(i));
      for (const char ch : names[i]) {
        EXPECT_TRUE(std::islower(static_cast<unsigned char>(ch)) ||
                    std::isdigit(static_cast<unsigned char>(ch)) || ch == '_')
            << names[i];
      }
    }
    EXPECT_FALSE(FeatureIndex(channels, "no_such_feature").has_value());
  }
  // The grey layout is a prefix of the colour one, so grey-trained models read colour frames.
  const auto& grey = FeatureNames(1);
  const auto& colour = FeatureNames(3);
  ASSERT_GT(colour.size(), grey.size());
  EXPECT_TRUE(std::equal(grey.begin(), grey.end(), colour.begin()));
  EXPECT_TRUE(FeatureIndex(3, "red_mean").has_value());
  EXPECT_FALSE(FeatureIndex(1, "red_mean").has_value());

  FeatureExtractor fx = MakeExtractor();
  const Terrain t = DunesPlainsLake();
  for (const int channels : {1, 3}) {
    const View v = Look(t, PoseAt({0, 0, 300}, 0, 0, 0), 160, 120, channels, 2.0);
    auto r = fx.Extract(v.image, &v.metadata, &t.frame());
    ASSERT_TRUE(r.has_value()) << r.error().message;
    EXPECT_EQ(r->channels, channels);
    EXPECT_EQ(r->image_features.size(), FeatureNames(channels).size());
    ASSERT_FALSE(r->regions.empty());
    for (const RegionFeatures& region : r->regions) {
      EXPECT_EQ(region.values.size(), FeatureNames(channels).size());
      for (const double value : region.values) EXPECT_TRUE(std::isfinite(value));
    }
  }
}

TEST(FeatureExtractionOptions, DefaultsAreValidAndBadValuesAreRejectedByName) {
  EXPECT_TRUE(FeatureExtractionOptions{}.Validate().has_value());
  EXPECT_NE(FeatureExtractionOptions{}.Describe().find("superpixel_size_px=12"), std::string::npos);
  auto expect_rejected = [](FeatureExtractionOptions o, const std::string& field) {
    const Status s = o.Validate();
    ASSERT_FALSE(s.has_value()) << field;
    EXPECT_NE(s.error().message.find(field), std::string::npos) << s.error().message;
    EXPECT_FALSE(FeatureExtractor::Create(o).has_value());
  };
  FeatureExtractionOptions o;
  o.superpixel_size_px = 1;
  expect_rejected(o, "superpixel_size_px");
  o = {};
  o.context_merge_threshold = std::nan("");
  expect_rejected(o, "context_merge_threshold");
  o = {};
  o.glcm_levels = 1000;
  expect_rejected(o, "glcm_levels");
  o = {};
  o.nodata_black_max = 200;
  o.nodata_white_min = 100;
  expect_rejected(o, "nodata_black_max");
  o = {};
  o.max_regions = 0;
  expect_rejected(o, "max_regions");
}

TEST(FeatureExtractor, RejectsMalformedImagesWithAClearError) {
  FeatureExtractor fx = MakeExtractor();
  Image empty;
  auto r = fx.Extract(empty, nullptr, nullptr);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("empty"), std::string::npos);

  Image two_channel{32, 32, 2, std::vector<std::uint8_t>(32 * 32 * 2, 100)};
  r = fx.Extract(two_channel, nullptr, nullptr);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("channels"), std::string::npos);

  Image short_buffer{32, 32, 3, std::vector<std::uint8_t>(100, 100)};
  ImageMetadata named;
  named.frame_name = "frame_0042.png";
  r = fx.Extract(short_buffer, &named, nullptr);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("frame_0042.png"), std::string::npos);
  EXPECT_NE(r.error().message.find("bytes"), std::string::npos);

  Image tiny{8, 8, 1, std::vector<std::uint8_t>(64, 100)};
  EXPECT_FALSE(fx.ExtractImageFeatures(tiny).has_value());
  EXPECT_FALSE(fx.Segment(tiny).has_value());

  // The smallest accepted image, and a featureless one, go through every stage.
  for (const Image& image : {Image{16, 16, 1, std::vector<std::uint8_t>(256, 77)},
                             Image{40, 30, 3, std::vector<std::uint8_t>(40 * 30 * 3, 140)}}) {
    auto ok = fx.Extract(image, nullptr, nullptr);
    ASSERT_TRUE(ok.has_value()) << ok.error().message;
    EXPECT_EQ(ok->regions.size(), 1U);
    for (const double value : ok->image_features) EXPECT_TRUE(std::isfinite(value));
    for (const double value : ok->regions[0].values) EXPECT_TRUE(std::isfinite(value));
  }
}

TEST(FeatureExtraction, SegmentationFollowsTheSimulatedTerrainUnits) {
  const Terrain t = DunesPlainsLake();
  FeatureExtractor fx = MakeExtractor();
  for (const int channels : {1, 3}) {
    const View v = Look(t, PoseAt({0, 0, 300}, 20, 4, -3), 320, 240, channels, 2.0);
    auto r = fx.Extract(v.image, &v.metadata, &t.frame());
    ASSERT_TRUE(r.has_value()) << r.error().message;
    const std::vector<int> units = TrueUnits(t, v);
    const double purity = Purity(r->labels, units, static_cast<int>(r->regions.size()));
    EXPECT_GT(purity, 0.9) << channels << " channels";
    // Not purity by shattering: four units in view (dunes, plain, two lakes) give a handful of
    // regions, and the dune field -- bright crests and dark troughs -- is one of them.
    EXPECT_LE(r->regions.size(), 10U) << channels << " channels";
    const auto [dunes, dune_purity] = RegionOfUnit(*r, units, TerrainUnit::kDunes);
    EXPECT_GT(dune_purity, 0.9);
    int dune_pixels = 0;
    for (const int u : units) dune_pixels += u == static_cast<int>(TerrainUnit::kDunes);
    EXPECT_GT(r->regions[dunes].area_px, 0.8 * dune_pixels) << "dune field split";
  }
}

TEST(FeatureExtraction, SegmentationAgreesWithAGeneratedWorldsUnitMap) {
  TerrainSpec spec;
  spec.style = "titan";
  spec.seed = 3;
  spec.extent_m = 2000;
  spec.resolution_m = 2;
  auto terrain = MakeTerrain(spec, TestFrame(), "feature_extraction_test");
  ASSERT_TRUE(terrain.has_value()) << terrain.error().message;
  FeatureExtractor fx = MakeExtractor();
  // Over the lake shore and a channel: a view with several units, seen in colour.
  const View v = Look(*terrain, PoseAt({200, 400, 600}, 30, 2, 1), 512, 384, 3, 2.0);
  auto r = fx.Extract(v.image, &v.metadata, &terrain->frame());
  ASSERT_TRUE(r.has_value()) << r.error().message;
  const std::vector<int> units = TrueUnits(*terrain, v);
  std::set<int> seen(units.begin(), units.end());
  EXPECT_GE(seen.size(), 2U) << "the view should hold more than one unit";
  EXPECT_GT(Purity(r->labels, units, static_cast<int>(r->regions.size())), 0.8);
}

TEST(FeatureExtraction, RegionFeaturesSeparateDunesFromLake) {
  const Terrain t = DunesPlainsLake();
  FeatureExtractor fx = MakeExtractor();
  // Views of the same ground from different places: the within-unit spread is how much a
  // unit's features change between them, the separation how far dunes are from the lake.
  std::vector<std::vector<double>> dunes, lakes, all;
  for (const Pose& pose : {PoseAt({0, 0, 300}, 20, 4, -3), PoseAt({-60, -80, 320}, 75, -3, 2),
                           PoseAt({-40, 60, 280}, 140, 2, 5)}) {
    const View v = Look(t, pose, 320, 240, 3, 2.0, 11);
    auto r = fx.Extract(v.image, &v.metadata, &t.frame());
    ASSERT_TRUE(r.has_value());
    const std::vector<int> units = TrueUnits(t, v);
    const auto [d, dp] = RegionOfUnit(*r, units, TerrainUnit::kDunes);
    const auto [l, lp] = RegionOfUnit(*r, units, TerrainUnit::kLake);
    ASSERT_GT(dp, 0.8);
    ASSERT_GT(lp, 0.8);
    ASSERT_NE(d, l);
    dunes.push_back(r->regions[d].values);
    lakes.push_back(r->regions[l].values);
    for (const RegionFeatures& region : r->regions) all.push_back(region.values);
  }
  // Appearance features (brightness, colour, gradient, texture) that do not depend on the view
  // direction, each z-scored over every region of the views, as a signature or novelty model
  // would see them. Shape and structure describe how much of a unit a view happens to hold, not
  // what the unit is.
  const auto& catalog = FeatureCatalog(3);
  std::vector<int> used;
  std::vector<double> mean, sd;
  for (int k = 0; k < static_cast<int>(catalog.size()); ++k) {
    const FeatureGroup g = catalog[k].group;
    // The per-orientation Gabor energies turn with the view's heading; their rotation-invariant
    // summaries (mean, anisotropy, rel) stay in.
    const bool turns_with_view =
        catalog[k].name.rfind("gabor_", 0) == 0 && catalog[k].name.find("_o") != std::string::npos;
    if (g == FeatureGroup::kShape || g == FeatureGroup::kStructure ||
        g == FeatureGroup::kDataQuality || turns_with_view) {
      continue;
    }
    double m = 0, v = 0;
    for (const auto& x : all) m += x[k] / all.size();
    for (const auto& x : all) v += (x[k] - m) * (x[k] - m) / all.size();
    used.push_back(k);
    mean.push_back(m);
    sd.push_back(std::sqrt(v) + 1e-9);
  }
  auto distance = [&](const std::vector<double>& a, const std::vector<double>& b) {
    double d2 = 0;
    for (std::size_t i = 0; i < used.size(); ++i) {
      const double z = (a[used[i]] - b[used[i]]) / sd[i];
      d2 += z * z;
    }
    return std::sqrt(d2 / used.size());
  };
  double within = 0, between = 1e300;
  for (std::size_t i = 0; i < dunes.size(); ++i) {
    for (std::size_t j = 0; j < dunes.size(); ++j) {
      between = std::min(between, distance(dunes[i], lakes[j]));
      if (i < j)
        within = std::max({within, distance(dunes[i], dunes[j]), distance(lakes[i], lakes[j])});
    }
  }
  EXPECT_GT(between, 3.0 * within) << "between " << between << " within " << within;
  // And for the reasons a geologist would give: the lake is darker and smoother, the dunes
  // carry energy near their crest spacing (about 22 px here) and oriented texture.
  for (std::size_t i = 0; i < dunes.size(); ++i) {
    EXPECT_LT(Feature(lakes[i], 3, "grey_mean"), 0.5 * Feature(dunes[i], 3, "grey_mean"));
    EXPECT_LT(Feature(lakes[i], 3, "gradient_rms"), 0.5 * Feature(dunes[i], 3, "gradient_rms"));
    EXPECT_GT(Feature(dunes[i], 3, "gabor_w16_mean"), 3.0 * Feature(lakes[i], 3, "gabor_w16_mean"));
    EXPECT_GT(Feature(dunes[i], 3, "gabor_w16_anisotropy"),
              Feature(lakes[i], 3, "gabor_w16_anisotropy"));
  }
}

TEST(FeatureExtraction, RegionGroundLocationLandsOnTheTrueLake) {
  // A flat plain with a round lake 60 m in radius, centred 70 m east and 40 m south of the
  // point beneath a tilted camera.
  const Eigen::Vector2d centre(70, -40);
  const double radius = 60;
  const Terrain t = BuildTerrain(800, [&](double e, double n) {
    Cell c =
        std::hypot(e - centre.x(), n - centre.y()) < radius ? LakeCell(e, n) : PlainsCell(e, n);
    c.elevation_m = 0.0F;
    return c;
  });
  FeatureExtractor fx = MakeExtractor();
  const View v = Look(t, PoseAt({0, 0, 350}, 35, 6, -4), 320, 240, 3, 2.0);
  auto r = fx.Extract(v.image, &v.metadata, &t.frame());
  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->geolocation, GeolocationStatus::kLocated) << r->geolocation_note;
  const std::vector<int> units = TrueUnits(t, v);
  const auto [lake, purity] = RegionOfUnit(*r, units, TerrainUnit::kLake);
  ASSERT_GT(purity, 0.9);
  const RegionFeatures& region = r->regions[lake];
  ASSERT_TRUE(region.ground.has_value());
  ASSERT_TRUE(region.ground->centroid_enu_m.has_value());
  ASSERT_TRUE(region.ground->centroid_geo.has_value());
  const Eigen::Vector3d at = *region.ground->centroid_enu_m;
  EXPECT_LT((at.head<2>() - centre).norm(), 3.0) << at.transpose();
  EXPECT_NEAR(at.z(), 0.0, 1e-6);
  EXPECT_NEAR(region.ground->area_m2, kPi * radius * radius, 0.08 * kPi * radius * radius);
  // lat/lon is the ENU point through the mission frame.
  const Eigen::Vector3d back = t.frame().ToEnu(*region.ground->centroid_geo);
  EXPECT_LT((back - at).norm(), 1e-3);
  // The pixel centroid, projected, would be pulled off by perspective; the ground centroid is
  // not. The whole frame's footprint sums the regions'.
  double sum = 0;
  for (const RegionFeatures& g : r->regions) sum += g.ground ? g.ground->area_m2 : 0.0;
  ASSERT_TRUE(r->image_ground.has_value());
  EXPECT_NEAR(r->image_ground->area_m2, sum, 1e-6 * sum);
  EXPECT_NEAR(r->image_ground->mean_gsd_m, 350.0 * 2.0 * std::tan(DegToRad(30.0)) / 320.0, 0.1);
}

TEST(FeatureExtraction, GeolocationDegradesWithTheMetadataAndSaysWhy) {
  const Terrain t = DunesPlainsLake();
  FeatureExtractor fx = MakeExtractor();
  const View v = Look(t, PoseAt({0, 0, 300}, 0, 0, 0), 160, 120, 1, 2.0);
  auto r = fx.Extract(v.image, nullptr, nullptr);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->geolocation, GeolocationStatus::kUnavailable);
  EXPECT_FALSE(r->image_ground.has_value());

  ImageMetadata no_gps = v.metadata;
  no_gps.gps_position.reset();
  r = fx.Extract(v.image, &no_gps, &t.frame());
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->geolocation, GeolocationStatus::kAreaOnly);
  EXPECT_NE(r->geolocation_note.find("gps_position"), std::string::npos);
  ASSERT_TRUE(r->image_ground.has_value());
  EXPECT_GT(r->image_ground->area_m2, 0.0);
  EXPECT_FALSE(r->image_ground->centroid_enu_m.has_value());

  r = fx.Extract(v.image, &v.metadata, nullptr);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->geolocation, GeolocationStatus::kAreaOnly);
  EXPECT_NE(r->geolocation_note.find("LocalFrame"), std::string::npos);

  ImageMetadata wrong_size = v.metadata;
  wrong_size.intrinsics->width_px = 640;
  r = fx.Extract(v.image, &wrong_size, &t.frame());
  ASSERT_TRUE(r.has_value()) << "bad metadata costs the location, not the features";
  EXPECT_EQ(r->geolocation, GeolocationStatus::kUnavailable);
  EXPECT_NE(r->geolocation_note.find("intrinsics"), std::string::npos);
  EXPECT_NE(r->geolocation_note.find("sim"), std::string::npos) << "names the frame";

  ImageMetadata negative_height = v.metadata;
  negative_height.height_agl_m = -5.0;
  r = fx.Extract(v.image, &negative_height, &t.frame());
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->geolocation, GeolocationStatus::kUnavailable);
  EXPECT_NE(r->geolocation_note.find("height_agl_m"), std::string::npos);
}

// A textured grey test card: value noise plus a gentle ramp, reproducible from the seed.
Image TestCard(int width, int height, std::uint64_t seed) {
  cv::Mat noise(height, width, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 40.0);
  cv::GaussianBlur(noise, noise, {0, 0}, 1.5);
  Image out{width, height, 1, std::vector<std::uint8_t>(static_cast<std::size_t>(width) * height)};
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      out.pixels[static_cast<std::size_t>(y) * width + x] =
          cv::saturate_cast<std::uint8_t>(110.0 + 30.0 * x / width + noise.at<float>(y, x));
    }
  }
  return out;
}

TEST(FeatureExtraction, NoDataAndSaturationAreFlagged) {
  FeatureExtractor fx = MakeExtractor();
  const std::vector<std::string>& names = FeatureNames(1);
  (void)names;
  const Image clean = TestCard(227, 227, 1);
  auto f = fx.ExtractImageFeatures(clean);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(Feature(*f, 1, "nodata_fraction"), 0.0);
  EXPECT_LT(Feature(*f, 1, "saturated_fraction"), 0.01);
  EXPECT_GT(Feature(*f, 1, "valid_fraction"), 0.99);

  // A map-projection border: the right 40% is black fill with JPEG-like ringing at its edge.
  Image edge = clean;
  for (int y = 0; y < edge.height; ++y) {
    for (int x = 136; x < edge.width; ++x) {
      edge.pixels[static_cast<std::size_t>(y) * edge.width + x] = x == 136 ? 2 : 0;
    }
  }
  f = fx.ExtractImageFeatures(edge);
  ASSERT_TRUE(f.has_value());
  EXPECT_NEAR(Feature(*f, 1, "nodata_fraction"), 91.0 / 227.0, 0.01);
  EXPECT_NEAR(Feature(*f, 1, "black_fraction"), 90.0 / 227.0, 0.01);
  // The appearance statistics describe the terrain, not the fill.
  auto clean_f = fx.ExtractImageFeatures(clean);
  EXPECT_NEAR(Feature(*f, 1, "grey_p05"), Feature(*clean_f, 1, "grey_p05"), 0.05);
  EXPECT_NEAR(Feature(*f, 1, "gradient_rms"), Feature(*clean_f, 1, "gradient_rms"),
              0.15 * Feature(*clean_f, 1, "gradient_rms"));
  // The segmentation gives the fill a region of its own, flagged as such.
  auto r = fx.Extract(edge, nullptr, nullptr);
  ASSERT_TRUE(r.has_value());
  bool fill_region = false;
  for (const RegionFeatures& region : r->regions) {
    const double nodata = Feature(region.values, 1, "nodata_fraction");
    EXPECT_TRUE(nodata > 0.95 || nodata < 0.05) << "fill mixed into terrain: " << nodata;
    fill_region = fill_region || nodata > 0.95;
  }
  EXPECT_TRUE(fill_region);

  // All black, all white: nothing but fill; white is also saturated.
  const Image black{64, 48, 3, std::vector<std::uint8_t>(64 * 48 * 3, 0)};
  const Image white{64, 48, 3, std::vector<std::uint8_t>(64 * 48 * 3, 255)};
  f = fx.ExtractImageFeatures(black);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(Feature(*f, 3, "nodata_fraction"), 1.0);
  EXPECT_EQ(Feature(*f, 3, "black_fraction"), 1.0);
  EXPECT_EQ(Feature(*f, 3, "valid_fraction"), 0.0);
  for (const double value : *f) EXPECT_TRUE(std::isfinite(value));
  f = fx.ExtractImageFeatures(white);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(Feature(*f, 3, "nodata_fraction"), 1.0);
  EXPECT_EQ(Feature(*f, 3, "saturated_fraction"), 1.0);

  // A few black shadow pixels are terrain, not fill.
  Image shadows = clean;
  for (int i = 0; i < 20; ++i) shadows.pixels[static_cast<std::size_t>(i * 2311 % (227 * 227))] = 0;
  f = fx.ExtractImageFeatures(shadows);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(Feature(*f, 1, "nodata_fraction"), 0.0);
  EXPECT_GT(Feature(*f, 1, "black_fraction"), 0.0);
}

TEST(FeatureExtraction, BlurLowersGradientEnergy) {
  FeatureExtractor fx = MakeExtractor();
  const Image sharp = TestCard(256, 192, 2);
  Image blurred = sharp;
  cv::Mat in(sharp.height, sharp.width, CV_8U, const_cast<std::uint8_t*>(sharp.pixels.data()));
  cv::Mat out(blurred.height, blurred.width, CV_8U, blurred.pixels.data());
  cv::GaussianBlur(in, out, {0, 0}, 2.0);
  auto a = fx.ExtractImageFeatures(sharp);
  auto b = fx.ExtractImageFeatures(blurred);
  ASSERT_TRUE(a && b);
  for (const char* name : {"gradient_rms", "laplacian_rms", "gradient_rel_rms", "laplacian_rel_rms",
                           "gabor_w4_mean"}) {
    EXPECT_LT(Feature(*b, 1, name), 0.6 * Feature(*a, 1, name)) << name;
  }
  // Brightness is unchanged by blur.
  EXPECT_NEAR(Feature(*b, 1, "grey_mean"), Feature(*a, 1, "grey_mean"), 0.005);
}

TEST(FeatureExtraction, GaborRespondsToAGratingAtItsWavelengthAndOrientation) {
  // A vertical-stripe grating (wave vector along x) of wavelength 8 px and amplitude 40 DN.
  Image grating{256, 256, 1, std::vector<std::uint8_t>(256 * 256)};
  for (int y = 0; y < 256; ++y) {
    for (int x = 0; x < 256; ++x) {
      grating.pixels[static_cast<std::size_t>(y) * 256 + x] =
          cv::saturate_cast<std::uint8_t>(128.0 + 40.0 * std::cos(2.0 * kPi * x / 8.0));
    }
  }
  FeatureExtractor fx = MakeExtractor();
  auto f = fx.ExtractImageFeatures(grating);
  ASSERT_TRUE(f.has_value());
  const double amplitude = 40.0 / 255.0;
  EXPECT_NEAR(Feature(*f, 1, "gabor_w8_o0"), amplitude, 0.15 * amplitude);
  EXPECT_LT(Feature(*f, 1, "gabor_w8_o90"), 0.1 * amplitude);
  EXPECT_LT(Feature(*f, 1, "gabor_w32_o0"), 0.1 * amplitude);
  EXPECT_GT(Feature(*f, 1, "gabor_w8_anisotropy"), 0.9);
  EXPECT_GT(Feature(*f, 1, "gradient_coherence"), 0.95);
  EXPECT_NEAR(Feature(*f, 1, "orientation_deg"), 0.0, 1e-6);  // the frame's own axis
  // A flat frame has no texture at all, and every LBP pattern is "all neighbours >= centre".
  const Image flat{64, 64, 1, std::vector<std::uint8_t>(64 * 64, 90)};
  f = fx.ExtractImageFeatures(flat);
  ASSERT_TRUE(f.has_value());
  EXPECT_LT(Feature(*f, 1, "gabor_w4_mean"), 1e-4);
  EXPECT_EQ(Feature(*f, 1, "gradient_rms"), 0.0);
  EXPECT_EQ(Feature(*f, 1, "lbp_r1_u8"), 1.0);
  EXPECT_NEAR(Feature(*f, 1, "grey_mean"), 90.0 / 255.0, 1e-12);
}

TEST(FeatureExtraction, IsDeterministicAndSegmentMatchesExtract) {
  const Terrain t = DunesPlainsLake();
  const View v = Look(t, PoseAt({20, -10, 300}, 50, 2, 2), 320, 240, 3, 2.0);
  FeatureExtractor a = MakeExtractor();
  FeatureExtractor b = MakeExtractor();
  auto ra = a.Extract(v.image, &v.metadata, &t.frame());
  auto rb = b.Extract(v.image, &v.metadata, &t.frame());
  auto ra2 = a.Extract(v.image, &v.metadata, &t.frame());  // reused buffers
  ASSERT_TRUE(ra && rb && ra2);
  EXPECT_EQ(ra->labels.labels, rb->labels.labels);
  EXPECT_EQ(ra->labels.labels, ra2->labels.labels);
  EXPECT_EQ(ra->image_features, rb->image_features);
  ASSERT_EQ(ra->regions.size(), ra2->regions.size());
  for (std::size_t i = 0; i < ra->regions.size(); ++i) {
    EXPECT_EQ(ra->regions[i].values, ra2->regions[i].values);
    EXPECT_EQ(ra->regions[i].values, rb->regions[i].values);
  }
  auto labels = a.Segment(v.image);
  ASSERT_TRUE(labels.has_value());
  EXPECT_EQ(labels->labels, ra->labels.labels);
  auto whole = a.ExtractImageFeatures(v.image);
  ASSERT_TRUE(whole.has_value());
  EXPECT_EQ(*whole, ra->image_features);

  // Region bookkeeping: ids, areas, neighbours and the label image agree.
  int total = 0;
  for (const RegionFeatures& region : ra->regions) {
    total += region.area_px;
    EXPECT_EQ(Feature(region.values, 3, "area_px"), region.area_px);
    for (const int n : region.neighbours) {
      const auto& back = ra->regions[n].neighbours;
      EXPECT_TRUE(std::binary_search(back.begin(), back.end(), region.id));
    }
  }
  EXPECT_EQ(total, v.image.width * v.image.height);
  const Image picture = RenderLabels(ra->labels, &v.image);
  EXPECT_EQ(picture.width, v.image.width);
  EXPECT_EQ(picture.channels, 3);
  EXPECT_EQ(picture.pixels.size(), v.image.pixels.size());
}

// Extract featurises the regions and the whole frame in the same passes over the maps; its
// whole-frame vector must be the one ExtractImageFeatures computes alone, bit for bit, also where
// no-data fill changes which pixels count (colour and grey frames with a fill border).
TEST(FeatureExtraction, WholeFrameFeaturesAreTheSameWithOrWithoutTheRegions) {
  const Terrain t = DunesPlainsLake();
  const View v = Look(t, PoseAt({20, -10, 300}, 50, 2, 2), 320, 240, 3, 2.0);
  Image bordered = v.image;
  for (int y = 0; y < bordered.height; ++y) {
    for (int x = 250; x < bordered.width; ++x) {
      for (int c = 0; c < 3; ++c) {
        bordered.pixels[(static_cast<std::size_t>(y) * bordered.width + x) * 3 + c] = 0;
      }
    }
  }
  Image grey{v.image.width, v.image.height, 1, {}};
  grey.pixels.resize(static_cast<std::size_t>(grey.width) * grey.height);
  for (int y = 0; y < grey.height; ++y) {
    for (int x = 0; x < grey.width; ++x) {
      grey.pixels[static_cast<std::size_t>(y) * grey.width + x] =
          x < 40 ? 255 : bordered.at(x, y, 1);
    }
  }
  FeatureExtractor fx = MakeExtractor();
  for (const Image* image : std::vector<const Image*>{&v.image, &bordered, &grey}) {
    auto r = fx.Extract(*image, nullptr, nullptr);
    auto whole = fx.ExtractImageFeatures(*image);
    ASSERT_TRUE(r && whole);
    EXPECT_GE(r->regions.size(), 2U);
    EXPECT_EQ(r->image_features, *whole) << image->channels << " channels";
  }
  // The fill is seen as such (so the no-data paths ran).
  auto f = fx.ExtractImageFeatures(bordered);
  ASSERT_TRUE(f.has_value());
  EXPECT_NEAR(Feature(*f, 3, "nodata_fraction"), 70.0 / 320.0, 0.01);
  f = fx.ExtractImageFeatures(grey);
  ASSERT_TRUE(f.has_value());
  EXPECT_GT(Feature(*f, 1, "nodata_fraction"), 0.1);
}

// A full-size science frame is segmented into terrain units and every region featurised (its
// cost on one core is bench/perception_features's, against its target).
TEST(FeatureExtraction, SegmentsAndFeaturisesAFullSizeScienceFrame) {
  const Terrain t = DunesPlainsLake();
  const View v = Look(t, PoseAt({0, 0, 700}, 20, 3, -2), 1024, 768, 3, 2.0);
  FeatureExtractor fx = MakeExtractor();
  auto r = fx.Extract(v.image, &v.metadata, &t.frame());
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->labels.width, 1024);
  EXPECT_EQ(r->labels.height, 768);
  // Dunes, plain and lakes in view: more than one region, each with every feature, finite.
  ASSERT_GE(r->regions.size(), 2U);
  for (const RegionFeatures& region : r->regions) {
    ASSERT_EQ(region.values.size(), FeatureNames(3).size()) << region.id;
    for (double x : region.values) EXPECT_TRUE(std::isfinite(x)) << region.id;
  }
  EXPECT_EQ(r->geolocation, GeolocationStatus::kLocated) << r->geolocation_note;
}

TEST(FeatureExtraction, HiriseTileFeaturesAreFiniteAndFlagTheEdgeClass) {
  AEROASIS_REQUIRE_SHARED_DATA("hirise/labels.csv");
  const std::string dir = testing::SharedDataPath("hirise");
  std::ifstream labels(dir + "/labels.csv");
  ASSERT_TRUE(labels.good());
  std::string line;
  std::getline(labels, line);  // header
  std::map<std::string, std::vector<std::string>> by_class;
  while (std::getline(labels, line)) {
    std::stringstream row(line);
    std::string file, id, name;
    std::getline(row, file, ',');
    std::getline(row, id, ',');
    std::getline(row, name, ',');
    if (by_class[name].size() < 3) by_class[name].push_back(file);
  }
  ASSERT_GE(by_class.size(), 5U);
  FeatureExtractor fx = MakeExtractor();
  const OneThread one_thread;
  std::vector<double> ms;
  for (const auto& [name, files] : by_class) {
    for (const std::string& file : files) {
      auto image = ReadImageFile(dir + "/images/" + file);
      ASSERT_TRUE(image.has_value()) << image.error().message;
      ASSERT_EQ(image->channels, 1);
      const auto start = std::chrono::steady_clock::now();
      auto f = fx.ExtractImageFeatures(*image);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count());
      ASSERT_TRUE(f.has_value()) << file;
      ASSERT_EQ(f->size(), FeatureNames(1).size());
      for (std::size_t k = 0; k < f->size(); ++k) {
        EXPECT_TRUE(std::isfinite((*f)[k])) << file << " " << FeatureNames(1)[k];
      }
      if (name == "edge") {
        EXPECT_GT(Feature(*f, 1, "nodata_fraction"), 0.05) << file;
      }
    }
  }
  std::sort(ms.begin(), ms.end());
  std::printf(
      "227x227 HiRISE tile, one thread, whole-image features: median %.2f ms, best %.2f ms\n",
      ms[ms.size() / 2], ms.front());
}

}  // namespace
}  // namespace aeroasis
