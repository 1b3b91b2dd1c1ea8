// The georeferenced mosaic on a simulated survey with known truth: a landmark painted on the
// simulated ground lands within a few pixels of its true latitude and longitude; the refinement
// pulls badly placed frames together; registrations handed in (the navigator's loop closures)
// become overlap pairs when they agree with the poses; every frame is kept across a gap with no
// overlap; the tile cache and the mosaic size stay within their limits; the products parse.
#include "aeroasis/perception/mosaic.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>

#include "aeroasis/core/geodesy.hpp"
#include "common/temp_dir.hpp"
#include "perception/mapping_test_world.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::FlySurvey;
using testing::MappingRun;
using testing::PoseOf;

// A white 8 m square in a black 16 m square, on the first line of the survey.
const Eigen::Vector2d kLandmarkEn(110, 3);

void PaintLandmark(Terrain& t) {
  for (int row = 0; row < t.rows(); ++row) {
    for (int col = 0; col < t.cols(); ++col) {
      const Eigen::Vector2d d = t.CellCentre(col, row) - kLandmarkEn;
      const double r = d.cwiseAbs().maxCoeff();
      if (r > 8) continue;
      for (int b = 0; b < t.bands(); ++b) t.albedo(col, row, b) = r <= 4 ? 1.0F : 0.02F;
    }
  }
}

const MappingRun& Survey() {
  static const MappingRun run = [] {
    testing::SurveySpec spec;
    spec.edit_terrain = PaintLandmark;
    return FlySurvey(spec);
  }();
  return run;
}

// A fresh folder under this process's own temporary folder (removed when the tests end).
fs::path FreshDir(const std::string& name) {
  static const testing::UniqueTempDir base("mosaic_test");
  const fs::path dir = base / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Builds the mosaic of the survey the way the replay does: the navigator's registrations and
// poses, the smoothed trajectory as the final estimate.
MosaicBuilder BuildMosaic(const MappingRun& run, MosaicOptions options = {},
                          const std::function<FramePose(std::size_t, FramePose)>& perturb = {}) {
  auto builder = MosaicBuilder::Create(run.frame, options);
  EXPECT_TRUE(builder) << builder.error().message;
  for (std::size_t i = 0; i < run.frames.size(); ++i) {
    FramePose pose = PoseOf(run, i);
    if (perturb) pose = perturb(i, pose);
    const Registration* r = i > 0 ? &run.frames[i].report.registration : nullptr;
    auto added = builder->AddFrame(run.frames[i].image.image, pose, r);
    EXPECT_TRUE(added) << added.error().message;
  }
  auto summary = builder->Finish();
  EXPECT_TRUE(summary) << summary.error().message;
  return std::move(*builder);
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(Mosaic, LandmarkLandsWithinThreePixelsOfItsTrueLatLon) {
  const MappingRun& run = Survey();
  ASSERT_EQ(run.frames.size(), 24U);
  MosaicBuilder mosaic = BuildMosaic(run);
  const fs::path dir = FreshDir("landmark");
  ASSERT_TRUE(mosaic.WriteProducts(dir.string()));

  // Read the products back as a map tool would: the PNG and its geotransform in degrees.
  const nlohmann::json georef = nlohmann::json::parse(ReadText(dir / "mosaic.json"));
  const cv::Mat png = cv::imread((dir / "mosaic.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(png.empty());
  ASSERT_EQ(png.channels(), 4);
  ASSERT_EQ(png.cols, georef["width_px"].get<int>());
  ASSERT_EQ(png.rows, georef["height_px"].get<int>());
  EXPECT_EQ(georef["frame_count"].get<int>(), 24);
  EXPECT_EQ(georef["frames_rendered"].get<int>(), 24);
  const auto gt = georef["geotransform_deg"].get<std::vector<double>>();
  const double mpp = georef["metres_per_pixel"].get<double>();
  EXPECT_NEAR(mpp, 0.28, 0.03);  // the first frame's ground sample distance

  // Where the truth says the landmark is, in pixels of the PNG.
  const GeoPoint truth =
      run.frame.ToGeo(Eigen::Vector3d(kLandmarkEn.x(), kLandmarkEn.y(),
                                      run.terrain->ElevationAt(kLandmarkEn.x(), kLandmarkEn.y())));
  const double expected_col = (truth.lon_deg - gt[0]) / gt[1] - 0.5;
  const double expected_row = (truth.lat_deg - gt[3]) / gt[5] - 0.5;
  ASSERT_GT(expected_col, 40);
  ASSERT_GT(expected_row, 40);
  ASSERT_LT(expected_col, png.cols - 40);
  ASSERT_LT(expected_row, png.rows - 40);
  // The white square's centroid near there (the search window is ten times the bound).
  const cv::Rect window(static_cast<int>(expected_col) - 30, static_cast<int>(expected_row) - 30,
                        61, 61);
  cv::Mat grey;
  cv::cvtColor(png(window), grey, cv::COLOR_BGRA2GRAY);
  double lo = 0, hi = 0;
  cv::minMaxLoc(grey, &lo, &hi);
  ASSERT_GT(hi - lo, 100) << "no landmark in the window";
  cv::Mat bright = grey > 0.5 * (lo + hi);
  const cv::Moments m = cv::moments(bright, true);
  ASSERT_GT(m.m00, 100);  // about 28 x 28 px
  const double col = window.x + m.m10 / m.m00;
  const double row = window.y + m.m01 / m.m00;
  // Back to latitude and longitude through the product's geotransform, and the distance.
  GeoPoint found;
  found.lon_deg = gt[0] + (col + 0.5) * gt[1];
  found.lat_deg = gt[3] + (row + 0.5) * gt[5];
  const double error_m = SurfaceDistanceM(found, truth);
  const double error_px = error_m / mpp;
  RecordProperty("landmark_error_px", std::to_string(error_px));
  std::cout << "landmark error " << error_m << " m = " << error_px << " px\n";
  EXPECT_LT(error_px, 3.0);

  // The refinement had pairs to work with, including across the two lines.
  const MosaicSummary& s = mosaic.summary();
  EXPECT_TRUE(s.refined) << s.refinement_message;
  EXPECT_GE(s.consecutive_pairs_registered, 20);
  EXPECT_GE(s.overlap_pairs_registered, 3);
  EXPECT_LE(s.pair_rms_after_m, s.pair_rms_before_m);
  EXPECT_LT(s.pair_rms_after_m, 0.5);
}

TEST(Mosaic, KeepsRegistrationsHandedInAsOverlapPairsWhenTheyAgreeWithThePoses) {
  const MappingRun& run = Survey();
  // The replay's way: the navigator's loop closures are the overlaps; the mosaic registers none.
  MosaicOptions options;
  options.max_overlap_registrations_per_frame = 0;
  auto mosaic = MosaicBuilder::Create(run.frame, options);
  ASSERT_TRUE(mosaic);
  int handed = 0;
  int rejected_expected = 0;
  std::vector<Registration> shifted;  // one closure moved 150 px: not where the poses put it
  shifted.reserve(run.frames.size());
  for (std::size_t i = 0; i < run.frames.size(); ++i) {
    const FrameReport& report = run.frames[i].report;
    std::vector<MosaicBuilder::Overlap> overlaps;
    for (const LoopClosureReport& c : report.closures) {
      ASSERT_TRUE(c.registration.accepted());
      ASSERT_LT(c.keyframe_id, static_cast<int>(i));
      EXPECT_EQ(c.keyframe_name,
                run.frames[static_cast<std::size_t>(c.keyframe_id)].report.frame_name);
      overlaps.push_back({static_cast<std::size_t>(c.keyframe_id), &c.registration});
      ++handed;
      if (rejected_expected == 0) {
        Registration moved = c.registration;
        for (Eigen::Vector2d& p : moved.points_b) p.x() += 150;
        shifted.push_back(std::move(moved));
        overlaps.push_back({static_cast<std::size_t>(c.keyframe_id), &shifted.back()});
        ++rejected_expected;
      }
    }
    const Registration* previous = i > 0 ? &report.registration : nullptr;
    auto added = mosaic->AddFrame(run.frames[i].image.image, PoseOf(run, i), previous, overlaps);
    ASSERT_TRUE(added) << added.error().message;
  }
  auto s = mosaic->Finish();
  ASSERT_TRUE(s) << s.error().message;
  std::cout << handed << " closures handed in: " << s->overlap_pairs_registered << " kept, "
            << s->overlap_pairs_rejected << " rejected; pair RMS " << s->pair_rms_before_m
            << " m -> " << s->pair_rms_after_m << " m\n";
  ASSERT_GE(handed, 3);
  EXPECT_EQ(rejected_expected, 1);
  EXPECT_EQ(s->overlap_pairs_rejected, 1);
  EXPECT_EQ(s->overlap_pairs_registered, handed);
  EXPECT_TRUE(s->refined) << s->refinement_message;
  EXPECT_LT(s->pair_rms_after_m, 0.5);
}

TEST(Mosaic, RefinementPullsMisplacedFramesTogether) {
  const MappingRun& run = Survey();
  // Every other frame 3 m off and turned 2 degrees, and told so by its sigmas.
  MosaicBuilder mosaic = BuildMosaic(run, {}, [](std::size_t i, FramePose p) {
    const double sign = i % 2 ? 1.0 : -1.0;
    p.position_enu_m.x() += 3.0 * sign;
    p.heading_deg += 2.0 * sign;
    p.position_sigma_m = 3;
    p.heading_sigma_deg = 2;
    return p;
  });
  const MosaicSummary& s = mosaic.summary();
  std::cout << "pair RMS " << s.pair_rms_before_m << " m -> " << s.pair_rms_after_m << " m, "
            << s.refinement_message << "\n";
  EXPECT_TRUE(s.refined);
  EXPECT_GT(s.pair_rms_before_m, 2.0);
  EXPECT_LT(s.pair_rms_after_m, 0.5);
  EXPECT_GT(s.mean_position_change_m, 1.5);
}

TEST(Mosaic, KeepsEveryFrameAcrossAGapWithNoOverlap) {
  const MappingRun& run = Survey();
  // The first line with its middle frames missing: the frame after the gap shares no ground with
  // the one before it. The mosaic registers the frames itself.
  MosaicOptions options;
  options.max_overlap_registrations_per_frame = 0;
  auto mosaic = MosaicBuilder::Create(run.frame, options);
  ASSERT_TRUE(mosaic);
  int added = 0;
  for (std::size_t i = 0; i < 11; ++i) {
    if (i >= 3 && i < 9) continue;
    auto r = mosaic->AddFrame(run.frames[i].image.image, PoseOf(run, i));
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_TRUE(r->rendered) << r->reason;
    EXPECT_EQ(r->registered_to_previous, added > 0 && i != 9) << "frame " << i;
    ++added;
  }
  auto s = mosaic->Finish();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->frames, 5);
  EXPECT_EQ(s->frames_rendered, 5);
  EXPECT_EQ(s->consecutive_pairs_registered, 3);
  // Both ends are in the overview.
  MosaicGeoreference g;
  const Image overview = mosaic->Overview(&g);
  ASSERT_FALSE(overview.empty());
  for (std::size_t i : {std::size_t{0}, std::size_t{10}}) {
    const Eigen::Vector2d p = g.EnToPixel(run.frames[i].truth.position_enu_m.head<2>());
    const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
    ASSERT_TRUE(x >= 0 && y >= 0 && x < overview.width && y < overview.height) << "frame " << i;
    EXPECT_EQ(overview.at(x, y, 3), 255) << "frame " << i << " is not in the mosaic";
  }
}

TEST(Mosaic, DoesNotRetryAPairTheNavigatorRejected) {
  const MappingRun& run = Survey();
  // Three frames of the first line, which the mosaic registers itself when told nothing: the
  // second comes with a rejected registration (the navigator tried and failed), the third with
  // none.
  auto mosaic = MosaicBuilder::Create(run.frame, {});
  ASSERT_TRUE(mosaic);
  Registration rejected;
  rejected.status = RegistrationStatus::kTooFewInliers;
  const Registration* told[] = {nullptr, &rejected, nullptr};
  for (std::size_t i = 0; i < 3; ++i) {
    auto r = mosaic->AddFrame(run.frames[i].image.image, PoseOf(run, i), told[i]);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(r->registered_to_previous, i == 2) << "frame " << i;
  }
  auto s = mosaic->Finish();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->consecutive_pairs_registered, 1);
  EXPECT_EQ(s->frames_rendered, 3);
}

TEST(Mosaic, AUniformFrameFillsItsFootprintWithItsColour) {
  const MappingRun& run = Survey();
  // One frame of a single colour, at its pose, without gains or vignetting: the blend must give
  // back that colour everywhere it reaches, and reach the whole footprint (no block left out).
  MosaicOptions options;
  options.gain_compensation = false;
  options.vignetting_correction = false;
  options.refine = false;
  auto mosaic = MosaicBuilder::Create(run.frame, options);
  ASSERT_TRUE(mosaic);
  const FramePose pose = PoseOf(run, 5);
  Image uniform = run.frames[5].image.image;
  uniform.channels = 3;
  uniform.pixels.resize(static_cast<std::size_t>(uniform.width) * uniform.height * 3);
  for (std::size_t i = 0; i < uniform.pixels.size(); ++i) {
    uniform.pixels[i] = static_cast<std::uint8_t>(60 + 70 * (i % 3));  // B 60, G 130, R 200
  }
  ASSERT_TRUE(mosaic->AddFrame(uniform, pose));
  ASSERT_TRUE(mosaic->Finish());
  MosaicGeoreference g;
  const Image overview = mosaic->Overview(&g);
  ASSERT_FALSE(overview.empty());
  long covered = 0;
  int worst = 0;
  for (int y = 0; y < overview.height; ++y) {
    for (int x = 0; x < overview.width; ++x) {
      if (overview.at(x, y, 3) == 0) continue;
      ++covered;
      for (int c = 0; c < 3; ++c)
        worst = std::max(worst, std::abs(overview.at(x, y, c) - (60 + 70 * c)));
    }
  }
  EXPECT_LE(worst, 1);
  // The footprint's area on the ground (its four corners, shoelace) in overview pixels.
  const CameraIntrinsics& k = pose.view.intrinsics;
  std::vector<Eigen::Vector2d> corners;
  for (const Eigen::Vector2d& c :
       {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(k.width_px - 0.5, -0.5),
        Eigen::Vector2d(k.width_px - 0.5, k.height_px - 0.5),
        Eigen::Vector2d(-0.5, k.height_px - 0.5)}) {
    auto ground = pose.GroundPoint(c, 1);
    ASSERT_TRUE(ground);
    corners.push_back(*ground);
  }
  double area_m2 = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d& a = corners[i];
    const Eigen::Vector2d& b = corners[(i + 1) % 4];
    area_m2 += 0.5 * (a.x() * b.y() - b.x() * a.y());
  }
  // The feathered edge where the weight (tent x * tent y)^3 is under the overview's 1e-6 is left
  // transparent: about 5.6 % of a lone frame's area.
  const double expected_px = std::abs(area_m2) / (g.metres_per_pixel * g.metres_per_pixel);
  EXPECT_GT(static_cast<double>(covered), 0.92 * expected_px);
  EXPECT_LT(static_cast<double>(covered), 1.01 * expected_px);
  // And no hole: the weight is log-concave along any line, so every row and every column of
  // the covered region is one run of pixels.
  const auto runs = [&](int n, int length, bool rows) {
    int bad = 0;
    for (int i = 0; i < n; ++i) {
      int starts = 0;
      bool inside = false;
      for (int j = 0; j < length; ++j) {
        const bool on = (rows ? overview.at(j, i, 3) : overview.at(i, j, 3)) != 0;
        if (on && !inside) ++starts;
        inside = on;
      }
      if (starts > 1) ++bad;
    }
    return bad;
  };
  EXPECT_EQ(runs(overview.height, overview.width, true), 0);
  EXPECT_EQ(runs(overview.width, overview.height, false), 0);
}

TEST(Mosaic, TileCacheAndMosaicSizeStayWithinTheirLimits) {
  const MappingRun& run = Survey();
  MosaicOptions options;
  options.tile_size_px = 32;
  options.max_cached_tiles = 6;
  options.max_mosaic_megapixels = 0.1;  // the survey covers about 0.4 Mpx at full resolution
  options.max_overview_side_px = 200;
  MosaicBuilder mosaic = BuildMosaic(run, options);
  const MosaicSummary& s = mosaic.summary();
  std::cout << "tiles " << s.tiles << ", max in memory " << s.max_tiles_in_memory << ", written "
            << s.tiles_written_to_disk << ", read " << s.tiles_read_from_disk << ", coarsenings "
            << s.coarsenings << ", " << s.metres_per_pixel << " m/px\n";
  EXPECT_LE(s.max_tiles_in_memory, 6);
  EXPECT_LE(mosaic.tiles_in_memory(), 6);
  EXPECT_GT(s.tiles, 6);  // most of the mosaic lived on disk
  EXPECT_GT(s.tiles_written_to_disk, s.tiles);
  EXPECT_GE(s.coarsenings, 1);
  EXPECT_LE(s.tiles * 32.0 * 32.0, 0.1e6);
  EXPECT_LE(std::max(s.overview.width_px, s.overview.height_px), 200);
  EXPECT_EQ(s.frames_rendered, 24);
}

// A mosaic delivered coarser than its full resolution (max_overview_side_px) is rendered at the
// delivered resolution, not finer, and shows the same ground as the full-resolution one reduced.
TEST(Mosaic, RendersAtTheDeliveredResolutionWhenTheFullOneWouldNotFit) {
  const MappingRun& run = Survey();
  MosaicBuilder full = BuildMosaic(run);
  const MosaicSummary& f = full.summary();
  ASSERT_DOUBLE_EQ(f.overview.metres_per_pixel, f.metres_per_pixel);
  const int full_side = std::max(f.overview.width_px, f.overview.height_px);

  MosaicOptions options;
  options.max_overview_side_px = full_side * 2 / 3;  // fits at half the full resolution
  MosaicBuilder reduced = BuildMosaic(run, options);
  const MosaicSummary& s = reduced.summary();
  EXPECT_DOUBLE_EQ(s.metres_per_pixel, 2 * f.metres_per_pixel);  // the tiles themselves
  EXPECT_DOUBLE_EQ(s.overview.metres_per_pixel, s.metres_per_pixel);
  EXPECT_LE(std::max(s.overview.width_px, s.overview.height_px), options.max_overview_side_px);
  EXPECT_LT(s.tiles, f.tiles);
  EXPECT_EQ(s.frames_rendered, f.frames_rendered);

  // The same ground point in both: colours agree where both mosaics cover it, averaged over the
  // full-resolution pixels a reduced pixel spans.
  MosaicGeoreference gf, gs;
  const Image a = full.Overview(&gf);
  const Image b = reduced.Overview(&gs);
  double sum = 0;
  int n = 0;
  for (int y = 2; y < b.height - 2; y += 3) {
    for (int x = 2; x < b.width - 2; x += 3) {
      if (b.at(x, y, 3) != 255) continue;
      const Eigen::Vector2d p = gf.EnToPixel(gs.PixelToEn(Eigen::Vector2d(x, y)));
      const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= a.width || y0 + 1 >= a.height) continue;
      bool covered = true;
      double mean_a = 0;
      for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
          covered = covered && a.at(x0 + dx, y0 + dy, 3) == 255;
          mean_a += a.at(x0 + dx, y0 + dy, 1) / 4.0;
        }
      }
      if (!covered) continue;
      sum += std::abs(mean_a - b.at(x, y, 1));
      ++n;
    }
  }
  ASSERT_GT(n, 1000);
  std::cout << "full " << f.metres_per_pixel << " m/px, " << f.tiles << " tiles; reduced "
            << s.metres_per_pixel << " m/px, " << s.tiles << " tiles; mean |difference| " << sum / n
            << " grey levels over " << n << " points\n";
  EXPECT_LT(sum / n, 6.0);
}

TEST(Mosaic, ProductsParseAndAgree) {
  const MappingRun& run = Survey();
  MosaicBuilder mosaic = BuildMosaic(run);
  const fs::path dir = FreshDir("products");
  ASSERT_TRUE(mosaic.WriteProducts(dir.string()));
  const nlohmann::json georef = nlohmann::json::parse(ReadText(dir / "mosaic.json"));
  EXPECT_EQ(georef["image"], "mosaic.png");
  EXPECT_EQ(georef["frames"].size(), 24U);
  const auto gt_enu = georef["geotransform_enu_m"].get<std::vector<double>>();
  ASSERT_EQ(gt_enu.size(), 6U);
  EXPECT_GT(gt_enu[1], 0);
  EXPECT_LT(gt_enu[5], 0);
  const auto nw = georef["corners_lat_lon_deg"]["north_west"].get<std::vector<double>>();
  const auto se = georef["corners_lat_lon_deg"]["south_east"].get<std::vector<double>>();
  EXPECT_GT(nw[0], se[0]);  // north of
  EXPECT_LT(nw[1], se[1]);  // west of
  EXPECT_NEAR(nw[0], 34.6, 0.01);
  EXPECT_NEAR(nw[1], -117.38, 0.01);

  const nlohmann::json geojson = nlohmann::json::parse(ReadText(dir / "mosaic.geojson"));
  EXPECT_EQ(geojson["type"], "FeatureCollection");
  ASSERT_EQ(geojson["features"].size(), 24U + 2U);  // the mosaic, each frame, the track
  const auto& outline = geojson["features"][0];
  EXPECT_EQ(outline["geometry"]["type"], "Polygon");
  const auto& ring = outline["geometry"]["coordinates"][0];
  ASSERT_EQ(ring.size(), 5U);
  EXPECT_EQ(ring.front(), ring.back());
  EXPECT_NEAR(ring[0][0].get<double>(), nw[1], 1e-9);  // GeoJSON is lon, lat
  EXPECT_NEAR(ring[0][1].get<double>(), nw[0], 1e-9);
  EXPECT_EQ(geojson["features"].back()["geometry"]["type"], "LineString");

  const std::string kml = ReadText(dir / "mosaic.kml");
  EXPECT_NE(kml.find("<GroundOverlay>"), std::string::npos);
  EXPECT_NE(kml.find("<href>mosaic.png</href>"), std::string::npos);
  const auto tag = [&](const std::string& name) {
    const auto a = kml.find("<" + name + ">");
    const auto b = kml.find("</" + name + ">");
    EXPECT_NE(a, std::string::npos) << name;
    return std::stod(kml.substr(a + name.size() + 2, b - a - name.size() - 2));
  };
  EXPECT_GT(tag("north"), tag("south"));
  EXPECT_GT(tag("east"), tag("west"));

  // The run summary's JSON is the same figures.
  const nlohmann::json summary = nlohmann::json::parse(MosaicSummaryJson(mosaic.summary()));
  EXPECT_EQ(summary["frames"], 24);
  EXPECT_EQ(summary["overview"]["width_px"], georef["width_px"]);
}

TEST(Mosaic, RefusesBadInputNamingTheFrame) {
  const MappingRun& run = Survey();
  auto mosaic = MosaicBuilder::Create(run.frame, {});
  ASSERT_TRUE(mosaic);
  FramePose pose = PoseOf(run, 0);
  pose.frame_name = "NAV_0001.jpg";
  Image small = run.frames[0].image.image;
  small.width /= 2;
  auto r = mosaic->AddFrame(small, pose);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("NAV_0001.jpg"), std::string::npos) << r.error().message;
  pose.height_agl_m = -3;
  r = mosaic->AddFrame(run.frames[0].image.image, pose);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("height_agl_m"), std::string::npos) << r.error().message;
  EXPECT_EQ(mosaic->frame_count(), 0U);
  EXPECT_FALSE(mosaic->WriteProducts(FreshDir("unfinished").string()));
}

TEST(MosaicOptions, ValidationNamesTheField) {
  MosaicOptions o;
  EXPECT_TRUE(o.Validate());
  o.max_cached_tiles = 0;
  auto v = o.Validate();
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("max_cached_tiles"), std::string::npos);
  o = {};
  o.feather_exponent = -1;
  v = o.Validate();
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("feather_exponent"), std::string::npos);
}

}  // namespace
}  // namespace aeroasis
