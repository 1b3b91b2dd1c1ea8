// The embedded terrain-unit signatures (analysis/signatures/*.yaml): loadable by name, and on the
// missions' own terrains (learned from other seeds) they name the unit under the science camera.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/signature_library.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/mission/scenario.hpp"
#include "aeroasis/perception/feature_extraction.hpp"
#include "aeroasis/sim/camera.hpp"
#include "aeroasis/sim/terrain.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

TEST(SignatureLibrary, LoadsEachEmbeddedSetByName) {
  const auto names = EmbeddedSignatureSetNames();
  ASSERT_TRUE(std::is_sorted(names.begin(), names.end()));
  for (const char* name : {"mojave-units", "titan-units"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
    SCOPED_TRACE(name);
    auto set = LoadSignatureSet(name);
    ASSERT_TRUE(set) << set.error().message;
    EXPECT_EQ(set->feature_channels, 3);  // the science camera is colour
    for (const char* unit : {"plains", "lake", "dunes", "channel", "cryovolcanic_flow", "crater"}) {
      const auto i = set->Find(unit);
      ASSERT_TRUE(i) << unit;
      const Signature& s = set->signatures[*i];
      EXPECT_FALSE(s.artefact);
      // Plains are the background: never worth a site request (SelectSites' min_value is 0.3).
      if (std::string(unit) == "plains") {
        EXPECT_LT(s.science_value, 0.3);
      } else {
        EXPECT_GE(s.science_value, 0.5) << unit;
      }
    }
    // The other background class: regions straddling units.
    const auto boundary = set->Find("unit_boundary");
    ASSERT_TRUE(boundary);
    EXPECT_EQ(set->signatures[*boundary].science_value, 0.0);
  }
}

TEST(SignatureLibrary, UnknownNameListsTheEmbeddedSets) {
  auto set = LoadSignatureSet("venus-units");
  ASSERT_FALSE(set);
  EXPECT_NE(set.error().message.find("venus-units"), std::string::npos);
  EXPECT_NE(set.error().message.find("mojave-units, titan-units"), std::string::npos)
      << set.error().message;
}

TEST(SignatureLibrary, LoadsAFileAndNamesItInErrors) {
  const testing::UniqueTempDir temp("siglib");
  const std::filesystem::path& dir = temp.path();
  const std::string good = (dir / "mine.yaml").string();
  const std::string bad = (dir / "bad.yaml").string();
  {
    std::ofstream(good) << SignaturesToYaml(LoadSignatureSet("titan-units").value());
    std::ofstream(bad) << "format_version: 1\nfeature_channels: 3\nsignatures: 7\n";
  }
  auto set = LoadSignatureSet(good);
  ASSERT_TRUE(set) << set.error().message;
  EXPECT_EQ(set->signatures.size(), LoadSignatureSet("titan-units")->signatures.size());
  auto broken = LoadSignatureSet(bad);
  ASSERT_FALSE(broken);
  EXPECT_NE(broken.error().message.find(bad), std::string::npos) << broken.error().message;
}

// A mission's terrain and science camera, flown at the scenario's start altitude.
struct World {
  Scenario scenario;
  std::unique_ptr<Terrain> terrain;
  CameraModel camera;
  double altitude_z_m = 0;  // ENU z of the vehicle
};

World MissionWorld(const std::string& name) {
  World w;
  w.scenario = LoadScenario(name).value();
  const LocalFrame frame(w.scenario.origin, w.scenario.body);
  w.terrain = std::make_unique<Terrain>(MakeTerrain(w.scenario.terrain, frame, name).value());
  w.camera = CameraModel::DownLooking(w.scenario.science_camera);
  w.altitude_z_m = w.scenario.start_altitude_m - w.scenario.origin.alt_m;
  return w;
}

// Centre of the square of side `side_m` (on a grid of such squares) that `unit` covers most.
Eigen::Vector2d MostCovered(const Terrain& t, TerrainUnit unit, double side_m) {
  const int step = static_cast<int>(side_m / t.resolution_m());
  int best = -1;
  Eigen::Vector2d best_centre = Eigen::Vector2d::Zero();
  for (int r0 = step; r0 + 2 * step <= t.rows(); r0 += step / 2) {
    for (int c0 = step; c0 + 2 * step <= t.cols(); c0 += step / 2) {
      int n = 0;
      for (int r = r0; r < r0 + step; r += 4) {
        for (int c = c0; c < c0 + step; c += 4) n += t.unit(c, r) == unit ? 1 : 0;
      }
      if (n > best) {
        best = n;
        best_centre = t.CellCentre(c0 + step / 2, r0 + step / 2);
      }
    }
  }
  return best_centre;
}

// Recall is over ground area (a shoreline sliver counts less than the lake), precision over
// regions.
struct Tally {
  double truly_unit_m2 = 0;  // ground area of the located regions at least 75% on the unit
  double found_m2 = 0;       // ... of those whose best signature is the unit's
  int called_unit = 0;       // located regions whose best signature is the unit's
  int called_right = 0;      // ... of which at least half is on the unit
};

// Science views over `centre` at two headings, analysed as onboard (AnalyzeScene with metadata
// like SimulatedAerobot::Capture's, from the true pose). Each region is scored by the true units
// under its pixels (the segmentation is AnalyzeScene's: FeatureExtractor with the same options).
void ViewsOver(const World& w, ImageAnalyzer& analyzer, TerrainUnit unit,
               const Eigen::Vector2d& centre, Tally* tally) {
  Rng noise(5);
  auto segmenter = FeatureExtractor::Create(AnalyzerOptions{}.features).value();
  const std::string unit_name(TerrainUnitName(unit));
  for (const double yaw_deg : {30.0, 160.0}) {
    const Pose pose{Eigen::Vector3d(centre.x(), centre.y(), w.altitude_z_m),
                    Attitude{yaw_deg, 0.5, -0.5}};
    const Image image = RenderView(*w.terrain, w.camera, pose, &noise);
    ImageMetadata m;
    m.camera = CameraId::kScience;
    m.intrinsics = w.camera.intrinsics;
    m.rotation_body_from_camera = w.camera.rotation_body_from_camera;
    m.gps_position = w.terrain->frame().ToGeo(pose.position_enu_m);
    m.height_agl_m = pose.position_enu_m.z() - w.terrain->ElevationAt(centre.x(), centre.y());
    m.attitude = pose.attitude;
    auto scene = analyzer.AnalyzeScene(image, &m, &w.terrain->frame());
    ASSERT_TRUE(scene) << scene.error().message;
    EXPECT_EQ(scene->geolocation, GeolocationStatus::kLocated);
    const LabelImage labels = segmenter.Segment(image).value();
    // Per region: sampled pixels, and those whose ray lands on the unit.
    std::vector<int> samples(scene->regions.size(), 0), on_unit(scene->regions.size(), 0);
    for (int y = 2; y < labels.height; y += 4) {
      for (int x = 2; x < labels.width; x += 4) {
        const auto hit = w.terrain->IntersectRay(pose.position_enu_m,
                                                 w.camera.RayEnu(pose, Eigen::Vector2d(x, y)));
        const auto id = static_cast<std::size_t>(labels.at(x, y));
        if (!hit || id >= samples.size()) continue;
        ++samples[id];
        on_unit[id] += w.terrain->UnitAt(hit->x(), hit->y()) == unit ? 1 : 0;
      }
    }
    for (const RegionAnalysis& r : scene->regions) {
      const auto id = static_cast<std::size_t>(r.region_id);
      if (r.bad_data || !r.ground || !r.ground->centroid_enu_m || r.matches.best < 0 ||
          samples[id] == 0) {
        continue;
      }
      const double share = double(on_unit[id]) / samples[id];
      const bool called =
          analyzer.signatures().signatures[static_cast<std::size_t>(r.matches.best)].name ==
          unit_name;
      const double area_m2 = r.ground->area_m2;
      tally->truly_unit_m2 += share >= 0.75 ? area_m2 : 0.0;
      tally->found_m2 += share >= 0.75 && called ? area_m2 : 0.0;
      tally->called_unit += called ? 1 : 0;
      tally->called_right += called && share >= 0.5 ? 1 : 0;
    }
  }
}

// Views over the square of the map `unit` covers most: the located ground that is the unit is
// mostly called so (area recall), and the regions called the unit mostly are it (precision).
void ExpectFinds(const World& w, ImageAnalyzer& analyzer, TerrainUnit unit, double min_recall,
                 double min_precision) {
  const Eigen::Vector2d centre = MostCovered(*w.terrain, unit, 200.0 * w.terrain->resolution_m());
  Tally t;
  ASSERT_NO_FATAL_FAILURE(ViewsOver(w, analyzer, unit, centre, &t));
  const double recall = t.truly_unit_m2 > 0 ? t.found_m2 / t.truly_unit_m2 : 0.0;
  const double precision = t.called_unit > 0 ? double(t.called_right) / t.called_unit : 0.0;
  std::printf("%s %s at (%.0f, %.0f): area recall %.3f, precision %d/%d\n", w.scenario.name.c_str(),
              std::string(TerrainUnitName(unit)).c_str(), centre.x(), centre.y(), recall,
              t.called_right, t.called_unit);
  EXPECT_GT(t.truly_unit_m2, 0.0);
  EXPECT_GE(recall, min_recall);
  EXPECT_GE(t.called_unit, 3);
  EXPECT_GE(precision, min_precision);
}

TEST(TerrainSignatures, MojaveUnitsFindThePlayaAndTheDunesOfTheFieldDemo) {
  const World w = MissionWorld("field-demo");
  auto analyzer = ImageAnalyzer::Create(LoadSignatureSet("mojave-units").value()).value();
  // Measured (2 views each): area recall 0.998 (lake), 0.918 (dunes); precision 3/3, 79/79.
  ExpectFinds(w, analyzer, TerrainUnit::kLake, 0.9, 0.75);
  ExpectFinds(w, analyzer, TerrainUnit::kDunes, 0.8, 0.75);
}

TEST(TerrainSignatures, TitanUnitsFindTheLakeAndTheDunesOfTitanHuygens) {
  const World w = MissionWorld("titan-huygens");
  auto analyzer = ImageAnalyzer::Create(LoadSignatureSet("titan-units").value()).value();
  // Measured (2 views each): area recall 1.000 (lake), 1.000 (dunes); precision 8/8, 4/4.
  ExpectFinds(w, analyzer, TerrainUnit::kLake, 0.9, 0.75);
  ExpectFinds(w, analyzer, TerrainUnit::kDunes, 0.8, 0.75);
}

}  // namespace
}  // namespace aeroasis
