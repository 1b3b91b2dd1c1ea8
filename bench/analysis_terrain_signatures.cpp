// Signatures of the simulated terrain units, learned the way a science team would: from earlier
// imagery of OTHER ground. The tool renders science-camera views of a TRAINING terrain (the
// scenario's terrain style and size with another seed) at the scenario's science-camera geometry
// and altitude, segments and featurises them as onboard analysis does (FeatureExtractor with the
// analyzer's default options), and labels each located region by the terrain's true units over
// its pixels (RegionUnit: the majority unit when it covers at least --min-purity of them, channel
// for plains cut by enough channels, else mixed). It learns one logistic signature per unit, plains
// included, plus one for the mixed regions ("unit_boundary"); both are background classes with a
// science value near zero, so site selection never asks for them. Then it scores the signatures
// on the MISSION terrain (the scenario's own seed): per-unit region precision and recall; and,
// flying the scenario's route between its imaging targets, says which units onboard analysis
// finds and where (ENU metres), next to where the true units are.
//
// The embedded signature sets were made with (from the repository root, Release build):
// clang-format off
//   build/bench/analysis_terrain_signatures --scenario field-demo --out analysis/signatures/mojave-units.yaml
//   build/bench/analysis_terrain_signatures --scenario titan-huygens --out analysis/signatures/titan-units.yaml
// clang-format on
// Evaluate an existing set (embedded name or file) without learning:
//   build/bench/analysis_terrain_signatures --scenario field-demo --signatures mojave-units
//
// Options: --scenario NAME|FILE, --out FILE, --signatures NAME|FILE, --training-seed N (default:
// the scenario's terrain seed + 1000), --train-views N and --eval-views N (views centred on each
// unit, plus as many at random places), --view-seed N, --min-purity F, --drainage-fraction F,
// --l1-penalty F (SignatureLearningOptions), --agl-m M (default: the scenario's start altitude
// above its plains), --no-mixed-class (no unit_boundary signature), --no-transect, and for the
// transect's site selection (default: the onboard one) --cluster-radius-m M, --min-support N.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/signature_library.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/analysis/site_selection.hpp"
#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/mission/scenario.hpp"
#include "aeroasis/perception/feature_extraction.hpp"
#include "aeroasis/sim/camera.hpp"
#include "aeroasis/sim/terrain.hpp"

using namespace aeroasis;

namespace {

struct ToolOptions {
  std::string scenario = "field-demo";
  std::string out_path;    // write the learned set here
  std::string signatures;  // evaluate this set instead of learning one
  std::optional<std::uint64_t> training_seed;
  int train_views_per_unit = 12;
  int eval_views_per_unit = 6;
  std::uint64_t view_seed = 1;
  double min_purity = 0.75;  // a region's majority unit must cover this fraction of its pixels
  double drainage_fraction = 0.15;  // plains with this much channel are channel (RegionUnit)
  std::optional<double> agl_m;
  bool transect = true;
  SiteSelectionOptions sites = OnboardSiteSelectionOptions();  // for the transect
  // Learn a background signature (kMixedClass, science value 0) from the mixed regions too, so
  // that regions straddling units -- a dune field's edge, a shore -- are not claimed by the unit
  // that fits them least badly (at Titan, mostly the channel signature).
  bool learn_mixed = true;
  // l1_penalty 0.01 rather than the library's 0.02: with about 2000-4000 regions it keeps 5-35
  // features per unit and confuses fewer dune regions with channels and craters.
  SignatureLearningOptions learning = [] {
    SignatureLearningOptions o;
    o.l1_penalty = 0.01;
    return o;
  }();
  // Truth labels sample every this many pixels of a view (both directions).
  int truth_step_px = 4;
  // Regions with more no-data fill than this are left out (views reaching past the map's edge).
  double max_nodata_fraction = 0.05;
};

constexpr std::array<TerrainUnit, kTerrainUnitCount> kUnits = {
    TerrainUnit::kPlains,           TerrainUnit::kLake,  TerrainUnit::kDunes, TerrainUnit::kChannel,
    TerrainUnit::kCryovolcanicFlow, TerrainUnit::kCrater};

constexpr const char* kMixedClass = "unit_boundary";

// What a confident match of each unit is worth to the science team (plains: background).
double ScienceValue(TerrainUnit unit) {
  switch (unit) {
    case TerrainUnit::kPlains:
      return 0.05;
    case TerrainUnit::kLake:
      return 0.9;
    case TerrainUnit::kDunes:
      return 0.7;
    case TerrainUnit::kChannel:
      return 0.8;
    case TerrainUnit::kCryovolcanicFlow:
      return 0.8;
    case TerrainUnit::kCrater:
      return 0.6;
  }
  return 0.0;
}

// For the person reading the file; the colours are sim/src/terrain_generator.cpp's palettes.
std::string Description(TerrainUnit unit, const std::string& style) {
  const bool titan = style == "titan";
  switch (unit) {
    case TerrainUnit::kPlains:
      return titan ? "background: grey-brown organic plains between the units"
                   : "background: tan alluvial plains between the units";
    case TerrainUnit::kLake:
      return titan ? "liquid-methane lake: black, smooth, flat"
                   : "playa (dry lake bed): white, smooth, flat";
    case TerrainUnit::kDunes:
      return titan ? "dune field: dark organic-sand crests, east-west, on brighter interdunes"
                   : "dune field: pale sand crests on darker interdunes";
    case TerrainUnit::kChannel:
      return titan ? "drainage system: plains cut by dark channels running to a lake"
                   : "wash: grey dry channel, and plains cut by washes, running to the playa";
    case TerrainUnit::kCryovolcanicFlow:
      return titan ? "cryovolcanic flow: bright water ice, lobate, rough"
                   : "lava flow: black basalt, lobate, rough";
    case TerrainUnit::kCrater:
      return "impact crater: dark floor, bright rim";
  }
  return "";
}

struct ViewGeometry {
  CameraModel camera;
  double agl_m = 0;
  double plains_z_m = 0;  // ENU z of the plains (the flight altitude is plains + agl)
  double half_width_m = 0, half_height_m = 0;  // of the nadir footprint on the plains
};

struct View {
  Pose pose;
  Image image;
  ImageMetadata metadata;
};

View RenderAt(const Terrain& terrain, const ViewGeometry& g, const Eigen::Vector2d& centre_en,
              double yaw_deg, Rng& rng) {
  View v;
  v.pose.position_enu_m = {centre_en.x(), centre_en.y(), g.plains_z_m + g.agl_m};
  // The gondola sways a little.
  v.pose.attitude = Attitude{WrapDeg360(yaw_deg), rng.Normal(0.0, 1.0), rng.Normal(0.0, 1.0)};
  v.image = RenderView(terrain, g.camera, v.pose, &rng);
  ImageMetadata& m = v.metadata;
  m.camera = CameraId::kScience;
  m.intrinsics = g.camera.intrinsics;
  m.rotation_body_from_camera = g.camera.rotation_body_from_camera;
  m.gps_position = terrain.frame().ToGeo(v.pose.position_enu_m);
  m.height_agl_m = v.pose.position_enu_m.z() - terrain.ElevationAt(centre_en.x(), centre_en.y());
  m.attitude = v.pose.attitude;
  return v;
}

// Per region: how many of its sampled pixels look at each true unit.
std::vector<std::array<int, kTerrainUnitCount>> TruthCounts(const Terrain& terrain,
                                                            const ViewGeometry& g, const View& v,
                                                            const LabelImage& labels, int regions,
                                                            int step_px) {
  std::vector<std::array<int, kTerrainUnitCount>> counts(static_cast<std::size_t>(regions));
  for (auto& c : counts) c.fill(0);
  for (int y = step_px / 2; y < labels.height; y += step_px) {
    for (int x = step_px / 2; x < labels.width; x += step_px) {
      const auto hit = terrain.IntersectRay(v.pose.position_enu_m,
                                            g.camera.RayEnu(v.pose, Eigen::Vector2d(x, y)));
      if (!hit) continue;
      const std::int32_t id = labels.at(x, y);
      if (id < 0 || id >= regions) continue;
      ++counts[static_cast<std::size_t>(id)]
              [static_cast<std::size_t>(terrain.UnitAt(hit->x(), hit->y()))];
    }
  }
  return counts;
}

// The unit a region shows: its majority unit when that covers at least `purity` of the sampled
// pixels -- except that plains cut by channels count as channel (a drainage system: at Titan's
// 9 m pixels a channel is a few pixels wide and no region is mostly channel) when channels cover
// at least `drainage_fraction` and plains the rest; plains with fewer channels than that, but
// more than a third of it, are mixed. nullopt: mixed, or fewer than min_samples samples.
std::optional<TerrainUnit> RegionUnit(const std::array<int, kTerrainUnitCount>& c, double purity,
                                      double drainage_fraction, int min_samples = 8) {
  int total = 0, best = 0;
  for (int u = 0; u < kTerrainUnitCount; ++u) {
    total += c[static_cast<std::size_t>(u)];
    if (c[static_cast<std::size_t>(u)] > c[static_cast<std::size_t>(best)]) best = u;
  }
  if (total < min_samples) return std::nullopt;
  const double channel = double(c[static_cast<std::size_t>(TerrainUnit::kChannel)]) / total;
  const double plains = double(c[static_cast<std::size_t>(TerrainUnit::kPlains)]) / total;
  if (channel + plains >= purity) {
    if (channel >= drainage_fraction) return TerrainUnit::kChannel;
    if (channel > drainage_fraction / 3) return std::nullopt;
  }
  if (c[static_cast<std::size_t>(best)] < purity * total) return std::nullopt;
  return static_cast<TerrainUnit>(best);
}

// View centres: for each unit, views centred on random cells of it; then as many at random places.
// Centres keep a footprint's half height inside the map (corners may reach past it; those regions
// are left out by their no-data fill).
struct ViewPlan {
  Eigen::Vector2d centre_en;
  double yaw_deg;
  std::string aim;  // the unit aimed at, or "random"
};

std::vector<ViewPlan> PlanViews(const Terrain& terrain, const ViewGeometry& g, int per_unit,
                                Rng& rng) {
  std::vector<ViewPlan> plans;
  const double margin = g.half_height_m;
  const double lo_e = terrain.west_m() + margin, hi_e = terrain.east_m() - margin;
  const double lo_n = terrain.south_m() + margin, hi_n = terrain.north_m() - margin;
  for (const TerrainUnit unit : kUnits) {
    int placed = 0;
    for (int tries = 0; tries < 200000 && placed < per_unit; ++tries) {
      const Eigen::Vector2d p(rng.Uniform(lo_e, hi_e), rng.Uniform(lo_n, hi_n));
      if (terrain.UnitAt(p.x(), p.y()) != unit) continue;
      plans.push_back({p, rng.Uniform(0.0, 360.0), std::string(TerrainUnitName(unit))});
      ++placed;
    }
    if (placed < per_unit) {
      fmt::print("  note: only {} views found over {}\n", placed, TerrainUnitName(unit));
    }
  }
  for (int i = 0; i < per_unit; ++i) {
    plans.push_back({Eigen::Vector2d(rng.Uniform(lo_e, hi_e), rng.Uniform(lo_n, hi_n)),
                     rng.Uniform(0.0, 360.0), "random"});
  }
  return plans;
}

struct LabelledRegion {
  TerrainUnit truth;  // for a mixed region: its majority unit
  std::vector<double> features;
  std::array<int, kTerrainUnitCount> counts{};  // sampled pixels per true unit
  int view = 0;
};

struct Harvest {
  std::vector<LabelledRegion> regions;  // pure ones (RegionUnit)
  std::vector<LabelledRegion> mixed;    // the others (not learned from; scored in evaluation)
  int views = 0;
  int located_regions = 0;
  int fill_regions = 0;
  double seconds = 0;
};

Harvest HarvestRegions(const Terrain& terrain, const ViewGeometry& g,
                       const std::vector<ViewPlan>& plans, FeatureExtractor& extractor,
                       const ToolOptions& opt, Rng& rng) {
  Harvest h;
  const auto t0 = std::chrono::steady_clock::now();
  const int nodata_index = FeatureIndex(g.camera.channels, "nodata_fraction").value();
  for (const ViewPlan& plan : plans) {
    const View v = RenderAt(terrain, g, plan.centre_en, plan.yaw_deg, rng);
    auto r = extractor.Extract(v.image, &v.metadata, &terrain.frame());
    if (!r) {
      fmt::print(stderr, "view {}: {}\n", h.views, r.error().message);
      continue;
    }
    const auto counts = TruthCounts(terrain, g, v, r->labels, static_cast<int>(r->regions.size()),
                                    opt.truth_step_px);
    for (const RegionFeatures& region : r->regions) {
      if (!region.ground || !region.ground->centroid_enu_m) continue;
      ++h.located_regions;
      if (region.values[static_cast<std::size_t>(nodata_index)] > opt.max_nodata_fraction) {
        ++h.fill_regions;
        continue;
      }
      const auto& c = counts[static_cast<std::size_t>(region.id)];
      if (const auto unit = RegionUnit(c, opt.min_purity, opt.drainage_fraction)) {
        h.regions.push_back({*unit, region.values, c, h.views});
      } else {
        const auto majority =
            static_cast<TerrainUnit>(std::max_element(c.begin(), c.end()) - c.begin());
        h.mixed.push_back({majority, region.values, c, h.views});
      }
    }
    ++h.views;
  }
  h.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return h;
}

std::string UnitCounts(const std::vector<LabelledRegion>& regions) {
  std::array<int, kTerrainUnitCount> n{};
  for (const LabelledRegion& r : regions) ++n[static_cast<std::size_t>(r.truth)];
  std::string s;
  for (const TerrainUnit u : kUnits) {
    s += fmt::format("{}{} {}", s.empty() ? "" : ", ", TerrainUnitName(u),
                     n[static_cast<std::size_t>(u)]);
  }
  return s;
}

struct Evaluation {
  std::string summary;  // one line per unit, for the YAML header
};

// Confusion of the signatures' best match against the true unit, per region; mixed regions are
// a row of their own (kMixedClass), which only the --learn-mixed signature gets right.
Evaluation Evaluate(const SignatureSet& set, const Harvest& h) {
  std::vector<std::string> names;
  for (const Signature& s : set.signatures) names.push_back(s.name);
  auto predict = [&](const LabelledRegion& r) {
    const SignatureMatches m = MatchAll(set, r.features);
    return m.best >= 0 ? names[static_cast<std::size_t>(m.best)] : std::string("none");
  };
  std::map<std::string, std::map<std::string, int>> confusion;  // [truth][predicted]
  for (const LabelledRegion& r : h.regions) {
    ++confusion[std::string(TerrainUnitName(r.truth))][predict(r)];
  }
  std::map<std::string, std::array<double, kTerrainUnitCount>> mixed_shares;  // summed shares
  for (const LabelledRegion& r : h.mixed) {
    const std::string p = predict(r);
    ++confusion[kMixedClass][p];
    int total = 0;
    for (const int c : r.counts) total += c;
    for (int u = 0; u < kTerrainUnitCount; ++u) {
      mixed_shares[p][static_cast<std::size_t>(u)] +=
          total > 0 ? double(r.counts[static_cast<std::size_t>(u)]) / total : 0.0;
    }
  }
  std::vector<std::string> rows;
  for (const TerrainUnit u : kUnits) rows.emplace_back(TerrainUnitName(u));
  rows.emplace_back(kMixedClass);
  fmt::print(
      "confusion (rows: true unit, columns: best signature) over {} pure and {} mixed "
      "regions:\n{:>18}",
      h.regions.size(), h.mixed.size(), "");
  for (const std::string& n : names) fmt::print(" {:>8.8}", n);
  fmt::print("\n");
  for (const std::string& t : rows) {
    fmt::print("{:>18}", t);
    for (const std::string& n : names) fmt::print(" {:>8}", confusion[t][n]);
    fmt::print("\n");
  }
  // precision: over the pure regions; "with mixed": over all, a unit's match on a mixed region
  // counting as wrong.
  Evaluation e;
  fmt::print("{:>18} {:>7} {:>9} {:>9} {:>9} {:>10}\n", "signature", "regions", "predicted",
             "precision", "recall", "with mixed");
  auto ratio = [](int a, int b) { return b > 0 ? fmt::format("{:.2f}", double(a) / b) : "-"; };
  for (const std::string& n : names) {
    int truth = 0, predicted_pure = 0, predicted_all = 0;
    for (const std::string& t : rows) {
      const int c = confusion[t][n];
      predicted_all += c;
      if (t != kMixedClass) predicted_pure += c;
      if (t == n) {
        for (const auto& [p, count] : confusion[t]) truth += count;
      }
    }
    const int hits = confusion[n][n];
    const std::string precision = n == kMixedClass ? "-" : ratio(hits, predicted_pure);
    fmt::print("{:>18} {:>7} {:>9} {:>9} {:>9} {:>10}\n", n, truth, predicted_all, precision,
               ratio(hits, truth), ratio(hits, predicted_all));
    e.summary += fmt::format("#   {:<18} {:>4} regions, precision {} ({} with mixed), recall {}\n",
                             n, truth, precision, ratio(hits, predicted_all), ratio(hits, truth));
  }
  fmt::print("mean true-unit shares of the mixed regions, by best signature:\n");
  for (const auto& [p, shares] : mixed_shares) {
    fmt::print("{:>18}", p);
    for (const TerrainUnit u : kUnits) {
      const double share = shares[static_cast<std::size_t>(u)] / confusion[kMixedClass][p];
      if (share >= 0.01) fmt::print(" {} {:.0f}%", TerrainUnitName(u), 100 * share);
    }
    fmt::print("\n");
  }
  return e;
}

// ---- Where the units are ---------------------------------------------------------------------

// Connected patches of each true unit on a coarse grid (a cell counts when any of its terrain
// cells has the unit, so thin channels stay connected): centroid, bounds and area.
void PrintUnitLayout(const Terrain& terrain, double cell_m, double min_area_m2) {
  const int step = std::max(1, static_cast<int>(std::lround(cell_m / terrain.resolution_m())));
  const int nc = (terrain.cols() + step - 1) / step, nr = (terrain.rows() + step - 1) / step;
  const double cm = step * terrain.resolution_m();
  fmt::print("true units of the mission terrain (patches on a {:.0f} m grid, ENU metres):\n", cm);
  for (const TerrainUnit unit : kUnits) {
    if (unit == TerrainUnit::kPlains) continue;
    std::vector<int> cells_of(static_cast<std::size_t>(nc * nr), 0);  // terrain cells of the unit
    for (int r = 0; r < terrain.rows(); ++r) {
      for (int c = 0; c < terrain.cols(); ++c) {
        if (terrain.unit(c, r) == unit)
          ++cells_of[static_cast<std::size_t>((r / step) * nc + c / step)];
      }
    }
    std::vector<int> patch(cells_of.size(), -1);
    int patches = 0;
    for (std::size_t start = 0; start < cells_of.size(); ++start) {
      if (cells_of[start] == 0 || patch[start] >= 0) continue;
      std::vector<std::size_t> stack{start};
      patch[start] = patches;
      double area = 0, se = 0, sn = 0;
      double e0 = 1e300, e1 = -1e300, n0 = 1e300, n1 = -1e300;
      while (!stack.empty()) {
        const std::size_t i = stack.back();
        stack.pop_back();
        const int c = static_cast<int>(i) % nc, r = static_cast<int>(i) / nc;
        const double a = cells_of[i] * terrain.resolution_m() * terrain.resolution_m();
        const double e = terrain.west_m() + (c + 0.5) * cm, n = terrain.north_m() - (r + 0.5) * cm;
        area += a;
        se += a * e;
        sn += a * n;
        e0 = std::min(e0, e - 0.5 * cm);
        e1 = std::max(e1, e + 0.5 * cm);
        n0 = std::min(n0, n - 0.5 * cm);
        n1 = std::max(n1, n + 0.5 * cm);
        for (int dr = -1; dr <= 1; ++dr) {
          for (int dc = -1; dc <= 1; ++dc) {
            const int cc = c + dc, rr = r + dr;
            if (cc < 0 || rr < 0 || cc >= nc || rr >= nr) continue;
            const std::size_t j = static_cast<std::size_t>(rr * nc + cc);
            if (cells_of[j] > 0 && patch[j] < 0) {
              patch[j] = patches;
              stack.push_back(j);
            }
          }
        }
      }
      ++patches;
      // Channels are thin: a drainage network covers a tenth of the area of a compact unit.
      if (area < (unit == TerrainUnit::kChannel ? 0.1 : 1.0) * min_area_m2) continue;
      fmt::print(
          "  {:<18} centre ({:>7.0f}, {:>7.0f})  E {:>7.0f}..{:>7.0f}  N {:>7.0f}..{:>7.0f}"
          "  area {:.2f} km2\n",
          TerrainUnitName(unit), se / area, sn / area, e0, e1, n0, n1, area / 1e6);
    }
  }
}

// The true units of a disc of the terrain (for matches known only by their ground centroid and
// area): the unit by RegionUnit's rule ("mixed" when none), and the shares of the units there.
struct DiscTruth {
  std::string unit;
  std::string shares;  // "plains 85%, channel 12%"
};

DiscTruth TruthAround(const Terrain& terrain, const Eigen::Vector2d& centre_en, double radius_m,
                      const ToolOptions& opt) {
  std::array<int, kTerrainUnitCount> counts{};
  const double step_m = std::max(terrain.resolution_m(), radius_m / 12);
  const int k = static_cast<int>(radius_m / step_m);
  int total = 0;
  for (int i = -k; i <= k; ++i) {
    for (int j = -k; j <= k; ++j) {
      if (i * i + j * j > k * k) continue;
      const Eigen::Vector2d p = centre_en + step_m * Eigen::Vector2d(i, j);
      ++counts[static_cast<std::size_t>(terrain.UnitAt(p.x(), p.y()))];
      ++total;
    }
  }
  DiscTruth t;
  const auto unit = RegionUnit(counts, opt.min_purity, opt.drainage_fraction, 1);
  t.unit = unit ? std::string(TerrainUnitName(*unit)) : "mixed";
  for (const TerrainUnit u : kUnits) {
    const double share = double(counts[static_cast<std::size_t>(u)]) / total;
    if (share < 0.01) continue;
    t.shares +=
        fmt::format("{}{} {:.0f}%", t.shares.empty() ? "" : ", ", TerrainUnitName(u), 100 * share);
  }
  return t;
}

double DistanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b, double* along_m) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-9), 0.0, 1.0);
  *along_m = t * ab.norm();
  return (p - (a + t * ab)).norm();
}

// Flies science views along the route's imaging targets, in order, and prints what onboard
// analysis (ImageAnalyzer::AnalyzeScene, then SelectSites with its defaults) finds, next to the
// true units under the swath.
void Transect(const Scenario& s, const Terrain& terrain, const ViewGeometry& g,
              const SignatureSet& set, const ToolOptions& opt, Rng& rng) {
  std::vector<std::pair<std::string, Eigen::Vector2d>> targets;
  for (const ScriptedActivity& a : s.route) {
    if (a.kind != ScriptedActivity::Kind::kImage) continue;
    targets.emplace_back(a.id, terrain.frame().ToEnu(a.target).head<2>());
  }
  if (targets.size() < 2) return;
  auto analyzer = ImageAnalyzer::Create(set).value();
  // The mission's survey cadence (one science frame per science_interval_s at its airspeed),
  // but no sparser than a 20% overlap of the frames along track.
  const double airspeed_mps =
      s.mission.airspeed_mps > 0 ? s.mission.airspeed_mps : s.start_airspeed_mps;
  const double spacing_m =
      std::min(1.6 * g.half_height_m, s.mission.science_interval_s * airspeed_mps);
  for (std::size_t leg = 0; leg + 1 < targets.size(); ++leg) {
    const Eigen::Vector2d a = targets[leg].second, b = targets[leg + 1].second;
    const double length_m = (b - a).norm();
    const double yaw_deg = HeadingDegOf(b - a);
    fmt::print(
        "\nleg {} ({:.0f}, {:.0f}) -> {} ({:.0f}, {:.0f}): {:.0f} m, heading {:.0f} deg, "
        "swath {:.0f} m\n",
        targets[leg].first, a.x(), a.y(), targets[leg + 1].first, b.x(), b.y(), length_m, yaw_deg,
        2 * g.half_width_m);
    // The truth under the swath: along-track runs where a unit covers >= 5% of the cross-track
    // samples (channels, being thin: 1%), runs closer than a quarter of a frame merged.
    const Eigen::Vector2d along = (b - a) / length_m, across(-along.y(), along.x());
    const double sample_m = std::max(terrain.resolution_m(), 10.0);
    const double merge_gap_m = 0.5 * g.half_height_m;
    const int across_n = static_cast<int>(2 * g.half_width_m / sample_m);
    struct Run {
      TerrainUnit unit;
      double start_m, end_m;
    };
    std::vector<Run> runs;
    std::array<int, kTerrainUnitCount> open{};  // index + 1 of the unit's open run in `runs`
    for (double t = 0; t <= length_m; t += sample_m) {
      std::array<int, kTerrainUnitCount> n{};
      for (int k = 0; k <= across_n; ++k) {
        const Eigen::Vector2d p = a + t * along + (-g.half_width_m + k * sample_m) * across;
        ++n[static_cast<std::size_t>(terrain.UnitAt(p.x(), p.y()))];
      }
      for (const TerrainUnit u : kUnits) {
        const auto i = static_cast<std::size_t>(u);
        const double min_share = u == TerrainUnit::kChannel ? 0.01 : 0.05;
        if (u == TerrainUnit::kPlains || n[i] < min_share * (across_n + 1)) continue;
        if (open[i] > 0 && t - runs[static_cast<std::size_t>(open[i] - 1)].end_m <= merge_gap_m) {
          runs[static_cast<std::size_t>(open[i] - 1)].end_m = t;
        } else {
          runs.push_back({u, t, t});
          open[i] = static_cast<int>(runs.size());
        }
      }
    }
    fmt::print("  true units in the swath (along-track metres from {}):\n", targets[leg].first);
    for (const Run& r : runs) {
      const Eigen::Vector2d p0 = a + r.start_m * along, p1 = a + r.end_m * along;
      fmt::print("    {:<18} {:>5.0f}..{:>5.0f} m   ENU ({:.0f}, {:.0f}) .. ({:.0f}, {:.0f})\n",
                 TerrainUnitName(r.unit), r.start_m, r.end_m, p0.x(), p0.y(), p1.x(), p1.y());
    }
    std::vector<GroundMatch> matches;
    // signature -> (regions, of which TruthAround agrees)
    std::map<std::string, std::pair<int, int>> found;
    int views = 0;
    for (double t = 0; t <= length_m; t += spacing_m, ++views) {
      const View v = RenderAt(terrain, g, a + t * along, yaw_deg, rng);
      auto scene = analyzer.AnalyzeScene(v.image, &v.metadata, &terrain.frame());
      if (!scene) continue;
      for (const GroundMatch& m : GroundMatches(*scene)) {
        matches.push_back(m);
        const std::string& name = set.signatures[static_cast<std::size_t>(m.signature)].name;
        const Eigen::Vector3d p = terrain.frame().ToEnu(m.location);
        auto& f = found[name];
        ++f.first;
        if (TruthAround(terrain, p.head<2>(), std::sqrt(m.area_m2 / kPi), opt).unit == name) {
          ++f.second;
        }
      }
    }
    fmt::print(
        "  {} views: located regions by best signature (of which the true unit of a disc of the "
        "region's area at its ground centroid agrees):",
        views);
    for (const auto& [name, f] : found) fmt::print(" {} {} ({})", name, f.first, f.second);
    fmt::print("\n  SelectSites requests (the onboard options), highest value first:\n");
    for (const ObservationRequest& r :
         SelectSites(matches, set, terrain.frame().body(), opt.sites)) {
      const Eigen::Vector3d p = terrain.frame().ToEnu(r.location);
      double along_m = 0;
      const double off_m = DistanceToSegment(p.head<2>(), a, b, &along_m);
      const DiscTruth truth = TruthAround(
          terrain, p.head<2>(), std::max(r.extent_m, std::sqrt(r.area_m2 / r.support / kPi)), opt);
      fmt::print(
          "    {:<18} ENU ({:>6.0f}, {:>6.0f})  {:>5.0f} m along, {:>4.0f} m off track  "
          "value {:.2f}  {}  support {}  extent {:.0f} m  truth: {} ({})\n",
          r.signature, p.x(), p.y(), along_m, off_m, r.value, SiteRequestKindName(r.kind),
          r.support, r.extent_m, truth.unit, truth.shares);
    }
  }
}

int Usage(const std::string& message) {
  fmt::print(stderr,
             "{}\nusage: analysis_terrain_signatures [--scenario NAME|FILE] [--out FILE.yaml] "
             "[--signatures NAME|FILE] [--training-seed N] [--train-views N] [--eval-views N] "
             "[--view-seed N] [--min-purity F] [--drainage-fraction F] [--l1-penalty F] [--agl-m "
             "M] [--no-mixed-class] [--no-transect] [--cluster-radius-m M] [--min-support N]\n",
             message);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  ToolOptions opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--no-transect") {
      opt.transect = false;
      continue;
    }
    if (a == "--no-mixed-class") {
      opt.learn_mixed = false;
      continue;
    }
    if (i + 1 >= argc) return Usage(a + ": expected a value");
    const std::string v = argv[++i];
    if (a == "--scenario") {
      opt.scenario = v;
    } else if (a == "--out") {
      opt.out_path = v;
    } else if (a == "--signatures") {
      opt.signatures = v;
    } else if (a == "--training-seed") {
      opt.training_seed = std::strtoull(v.c_str(), nullptr, 10);
    } else if (a == "--train-views") {
      opt.train_views_per_unit = std::atoi(v.c_str());
    } else if (a == "--eval-views") {
      opt.eval_views_per_unit = std::atoi(v.c_str());
    } else if (a == "--view-seed") {
      opt.view_seed = std::strtoull(v.c_str(), nullptr, 10);
    } else if (a == "--min-purity") {
      opt.min_purity = std::atof(v.c_str());
    } else if (a == "--drainage-fraction") {
      opt.drainage_fraction = std::atof(v.c_str());
    } else if (a == "--l1-penalty") {
      opt.learning.l1_penalty = std::atof(v.c_str());
    } else if (a == "--cluster-radius-m") {
      opt.sites.cluster_radius_m = std::atof(v.c_str());
    } else if (a == "--min-support") {
      opt.sites.min_support = std::atoi(v.c_str());
    } else if (a == "--agl-m") {
      opt.agl_m = std::atof(v.c_str());
    } else {
      return Usage("unknown option " + a);
    }
  }
  if (opt.train_views_per_unit < 1 || opt.eval_views_per_unit < 1 || opt.min_purity <= 0.5 ||
      opt.min_purity > 1.0 || opt.drainage_fraction <= 0.0 || opt.drainage_fraction >= 1.0) {
    return Usage(
        "--train-views and --eval-views must be >= 1, --min-purity in (0.5, 1], "
        "--drainage-fraction in (0, 1)");
  }
  if (Status valid = opt.learning.Validate(); !valid) return Usage(valid.error().message);
  if (Status valid = opt.sites.Validate(); !valid) return Usage(valid.error().message);
  auto scenario = LoadScenario(opt.scenario);
  if (!scenario) {
    fmt::print(stderr, "{}\n", scenario.error().message);
    return 1;
  }
  const Scenario& s = *scenario;
  if (s.terrain.source != TerrainSpec::Source::kGenerated) {
    fmt::print(stderr,
               "{}: terrain.source: expected a generated terrain (its units are the truth)\n",
               s.source);
    return 1;
  }
  const LocalFrame frame(s.origin, s.body);
  ViewGeometry g;
  g.camera = CameraModel::DownLooking(s.science_camera);
  g.plains_z_m = s.terrain.base_elevation_m - s.origin.alt_m;
  g.agl_m = opt.agl_m.value_or(s.start_altitude_m - s.terrain.base_elevation_m);
  g.half_width_m = g.agl_m * 0.5 * g.camera.intrinsics.width_px / g.camera.intrinsics.fx_px;
  g.half_height_m = g.agl_m * 0.5 * g.camera.intrinsics.height_px / g.camera.intrinsics.fy_px;
  const std::uint64_t training_seed = opt.training_seed.value_or(s.terrain.seed + 1000);
  fmt::print(
      "scenario {}: style {}, terrain {:.0f} m at {:.1f} m, science camera {}x{} hfov {:.0f} "
      "deg, {} channels, {:.0f} m above the plains (footprint {:.0f} x {:.0f} m, {:.2f} m/px)\n",
      s.name, s.terrain.style, s.terrain.extent_m, s.terrain.resolution_m,
      s.science_camera.width_px, s.science_camera.height_px, s.science_camera.hfov_deg,
      s.science_camera.channels, g.agl_m, 2 * g.half_width_m, 2 * g.half_height_m,
      2 * g.half_width_m / s.science_camera.width_px);
  const AnalyzerOptions analyzer_options;
  auto extractor = FeatureExtractor::Create(analyzer_options.features).value();
  const Rng root(opt.view_seed);

  SignatureSet set;
  std::string training_note;
  if (opt.signatures.empty()) {
    TerrainSpec spec = s.terrain;
    spec.seed = training_seed;
    const auto t0 = std::chrono::steady_clock::now();
    auto train_terrain = MakeTerrain(spec, frame, s.source + " (training terrain)");
    if (!train_terrain) {
      fmt::print(stderr, "{}\n", train_terrain.error().message);
      return 1;
    }
    fmt::print("training terrain: seed {} ({:.1f} s to generate)\n", training_seed,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    Rng rng = root.Fork("training-views");
    const auto plans = PlanViews(*train_terrain, g, opt.train_views_per_unit, rng);
    const Harvest train = HarvestRegions(*train_terrain, g, plans, extractor, opt, rng);
    fmt::print(
        "training: {} views ({:.1f} s), {} located regions: {} pure, {} mixed, {} with fill; "
        "{}\n",
        train.views, train.seconds, train.located_regions, train.regions.size(), train.mixed.size(),
        train.fill_regions, UnitCounts(train.regions));
    std::vector<LabelledExample> examples;
    for (const LabelledRegion& r : train.regions) {
      examples.push_back(
          {std::string(TerrainUnitName(r.truth)), fmt::format("view{}", r.view), r.features});
    }
    if (opt.learn_mixed) {
      for (const LabelledRegion& r : train.mixed) {
        examples.push_back({kMixedClass, fmt::format("view{}", r.view), r.features});
      }
    }
    const auto t1 = std::chrono::steady_clock::now();
    auto learned = LearnSignatures(examples, g.camera.channels, opt.learning);
    if (!learned) {
      fmt::print(stderr, "learning: {}\n", learned.error().message);
      return 1;
    }
    set = std::move(*learned);
    for (Signature& sig : set.signatures) {
      for (const TerrainUnit u : kUnits) {
        if (sig.name != TerrainUnitName(u)) continue;
        sig.science_value = ScienceValue(u);
        sig.description = Description(u, s.terrain.style);
      }
      if (sig.name == kMixedClass) {
        sig.science_value = 0.0;
        sig.description =
            "background: regions straddling units (mixed ground), so that no unit claims them";
      }
      sig.artefact = false;
    }
    fmt::print("learned {} signatures ({:.1f} s):", set.signatures.size(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count());
    for (const Signature& sig : set.signatures) {
      fmt::print(" {} ({} features)", sig.name, sig.features.size());
    }
    fmt::print("\n");
    training_note = fmt::format(
        "# Learned from {} regions of {} science-camera views ({}x{}, hfov {:.0f} deg, {:.0f} m "
        "above\n"
        "# the plains) of a training terrain (style {}, seed {}, {:.0f} m at {:.1f} m):\n#   {}.\n",
        train.regions.size(), train.views, s.science_camera.width_px, s.science_camera.height_px,
        s.science_camera.hfov_deg, g.agl_m, s.terrain.style, training_seed, s.terrain.extent_m,
        s.terrain.resolution_m, UnitCounts(train.regions));
  } else {
    auto loaded = LoadSignatureSet(opt.signatures);
    if (!loaded) {
      fmt::print(stderr, "{}\n", loaded.error().message);
      return 1;
    }
    set = std::move(*loaded);
  }

  // Evaluation on the mission's own terrain.
  const auto t2 = std::chrono::steady_clock::now();
  auto mission_terrain = MakeTerrain(s.terrain, frame, s.source);
  if (!mission_terrain) {
    fmt::print(stderr, "{}\n", mission_terrain.error().message);
    return 1;
  }
  fmt::print("\nmission terrain: seed {} ({:.1f} s to generate)\n", s.terrain.seed,
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t2).count());
  Rng eval_rng = root.Fork("evaluation-views");
  const auto eval_plans = PlanViews(*mission_terrain, g, opt.eval_views_per_unit, eval_rng);
  const Harvest eval = HarvestRegions(*mission_terrain, g, eval_plans, extractor, opt, eval_rng);
  fmt::print(
      "evaluation: {} views ({:.1f} s), {} located regions: {} pure, {} mixed, {} with fill\n",
      eval.views, eval.seconds, eval.located_regions, eval.regions.size(), eval.mixed.size(),
      eval.fill_regions);
  const Evaluation e = Evaluate(set, eval);

  if (!opt.out_path.empty()) {
    std::string text = fmt::format(
        "# Signatures of the units of a generated '{}' terrain (sim/terrain.hpp) as the\n"
        "# science camera sees them. Generated by (from the repository root, Release build):\n"
        "#   build/bench/analysis_terrain_signatures --scenario {} --out {}\n{}"
        "# A region's unit is its majority unit when that covers >= {:.0f}% of it; plains cut by\n"
        "# channels covering >= {:.0f}% of it are channel (a drainage system); other regions are\n"
        "# mixed. plains and {} (the mixed regions) are background classes (science value\n"
        "# near 0). Region precision and recall on the mission terrain (seed {}, {} views):\n{}",
        s.terrain.style, opt.scenario, opt.out_path, training_note, 100 * opt.min_purity,
        100 * opt.drainage_fraction, kMixedClass, s.terrain.seed, eval.views, e.summary);
    text += SignaturesToYaml(set);
    if (Status w = WriteFileAtomically(opt.out_path, text); !w) {
      fmt::print(stderr, "{}\n", w.error().message);
      return 1;
    }
    fmt::print("wrote {}\n", opt.out_path);
  }

  if (opt.transect) {
    fmt::print("\n");
    // Patches on a grid of a twentieth of the footprint's height, at least a hundredth of its area.
    PrintUnitLayout(*mission_terrain, g.half_height_m / 10,
                    4 * g.half_width_m * g.half_height_m / 100);
    Rng transect_rng = root.Fork("transect-views");
    Transect(s, *mission_terrain, g, set, opt, transect_rng);
  }
  return 0;
}
