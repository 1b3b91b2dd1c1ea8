#include "terrain_generator.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/random.hpp"

namespace aeroasis {

namespace {

using Vec2 = Eigen::Vector2d;
using Colour = std::array<float, 3>;  // B, G, R albedo

// The scenario loader's limit too; 8192 x 8192 cells already take over a gigabyte.
constexpr double kMaxCellsPerSide = 8192.0;
// The fBm sum has a standard deviation of about 0.22; this scale makes its 2nd-98th percentile
// span come out near relief_m, which is what TerrainSpec promises.
constexpr double kReliefScale = 1.1;

// ---------------------------------------------------------------------------------------------
// Noise. Value noise on a lattice whose values are hashed (Mix64) from the lattice indices and a
// seed, precomputed once over the area that will be sampled, so a sample is one table bilinear
// with a quintic fade: far cheaper than hashing four corners per sample, and the table grows with
// the area covered, not with the number of samples.

float HashToSigned(std::uint64_t seed, std::int64_t i, std::int64_t j) {
  const std::uint64_t h = Mix64(seed ^ Mix64(static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ULL +
                                             static_cast<std::uint64_t>(j)));
  return static_cast<float>(static_cast<double>(h >> 40) * (2.0 / 16777216.0) - 1.0);
}

// A uniform value in [-1, 1] per grid cell: the finest-scale grain of a surface.
float Grain(std::uint64_t seed, int col, int row) { return HashToSigned(seed, col, row); }

inline float Fade(float t) { return t * t * t * (t * (t * 6.0F - 15.0F) + 10.0F); }

inline double SmoothStep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

inline double Lerp(double a, double b, double t) { return a + (b - a) * t; }

struct Box {
  double west_m, south_m, east_m, north_m;

  static Box Around(const Vec2& centre, double half_size_m) {
    return {centre.x() - half_size_m, centre.y() - half_size_m, centre.x() + half_size_m,
            centre.y() + half_size_m};
  }
};

class ValueNoise {
 public:
  // Lattice spacings along and across the direction `angle_rad` (counter-clockwise from east), so
  // the noise can be stretched (dune crests) or just rotated (to hide the lattice axes).
  ValueNoise(std::uint64_t seed, const Box& box, double spacing_along_m, double spacing_across_m,
             double angle_rad) {
    assert(spacing_along_m > 0.0 && spacing_across_m > 0.0);
    const double c = std::cos(angle_rad);
    const double s = std::sin(angle_rad);
    ue_ = c / spacing_along_m;
    un_ = s / spacing_along_m;
    ve_ = -s / spacing_across_m;
    vn_ = c / spacing_across_m;
    double u_lo = 1e300, u_hi = -1e300, v_lo = 1e300, v_hi = -1e300;
    for (const double e : {box.west_m, box.east_m}) {
      for (const double n : {box.south_m, box.north_m}) {
        const double u = ue_ * e + un_ * n;
        const double v = ve_ * e + vn_ * n;
        u_lo = std::min(u_lo, u);
        u_hi = std::max(u_hi, u);
        v_lo = std::min(v_lo, v);
        v_hi = std::max(v_hi, v);
      }
    }
    const auto iu0 = static_cast<std::int64_t>(std::floor(u_lo)) - 1;
    const auto iv0 = static_cast<std::int64_t>(std::floor(v_lo)) - 1;
    nu_ = static_cast<int>(static_cast<std::int64_t>(std::floor(u_hi)) + 3 - iu0);
    nv_ = static_cast<int>(static_cast<std::int64_t>(std::floor(v_hi)) + 3 - iv0);
    u0_ = static_cast<double>(iu0);
    v0_ = static_cast<double>(iv0);
    table_.resize(static_cast<std::size_t>(nu_) * static_cast<std::size_t>(nv_));
    for (int j = 0; j < nv_; ++j) {
      for (int i = 0; i < nu_; ++i) {
        table_[static_cast<std::size_t>(j) * nu_ + i] = HashToSigned(seed, iu0 + i, iv0 + j);
      }
    }
  }

  // In [-1, 1]; outside the box it was built for, the border lattice values extend.
  float At(double east_m, double north_m) const {
    double u = ue_ * east_m + un_ * north_m - u0_;
    double v = ve_ * east_m + vn_ * north_m - v0_;
    u = std::clamp(u, 0.0, nu_ - 1.000001);
    v = std::clamp(v, 0.0, nv_ - 1.000001);
    const int iu = static_cast<int>(u);
    const int iv = static_cast<int>(v);
    const float fu = Fade(static_cast<float>(u - iu));
    const float fv = Fade(static_cast<float>(v - iv));
    const float* p = &table_[static_cast<std::size_t>(iv) * nu_ + iu];
    const float top = p[0] + fu * (p[1] - p[0]);
    const float bottom = p[nu_] + fu * (p[nu_ + 1] - p[nu_]);
    return top + fv * (bottom - top);
  }

 private:
  double ue_, un_, ve_, vn_;  // world metres to lattice units
  double u0_, v0_;            // lattice index of the table's first entry
  int nu_ = 0, nv_ = 0;
  std::vector<float> table_;
};

// Fractal sum of value-noise octaves, halving the spacing each octave down to finest_spacing_m;
// every octave is rotated by an irrational-ish angle so the lattice grain never lines up.
class Fbm {
 public:
  Fbm(std::uint64_t seed, const Box& box, double largest_spacing_m, double finest_spacing_m,
      double gain, int max_octaves = 8) {
    double spacing = largest_spacing_m;
    double amplitude = 1.0;
    double total = 0.0;
    for (int k = 0; k < max_octaves && (k == 0 || spacing >= finest_spacing_m); ++k) {
      octaves_.emplace_back(Mix64(seed + 0x51ED27ULL * (k + 1)), box, spacing, spacing,
                            0.61 + 1.13 * k);
      amplitudes_.push_back(static_cast<float>(amplitude));
      total += amplitude;
      spacing *= 0.5;
      amplitude *= gain;
    }
    for (float& a : amplitudes_) a = static_cast<float>(a / total);
  }

  // Roughly in [-1, 1] (standard deviation about 0.22).
  float At(double east_m, double north_m) const {
    float sum = 0.0F;
    for (std::size_t k = 0; k < octaves_.size(); ++k) {
      sum += amplitudes_[k] * octaves_[k].At(east_m, north_m);
    }
    return sum;
  }

 private:
  std::vector<ValueNoise> octaves_;
  std::vector<float> amplitudes_;
};

// Sparse round spots (pebbles, boulders, pits) on a jittered lattice: at most one per lattice
// cell, so a sample only looks at the 3 x 3 cells around it. Thresholded value noise would give
// square, lattice-aligned blobs instead.
class SpotField {
 public:
  SpotField(std::uint64_t seed, const Box& box, double spacing_m, double density)
      : spacing_m_(spacing_m) {
    assert(spacing_m > 0.0);
    i0_ = static_cast<int>(std::floor(box.west_m / spacing_m)) - 1;
    j0_ = static_cast<int>(std::floor(box.south_m / spacing_m)) - 1;
    ni_ = static_cast<int>(std::floor(box.east_m / spacing_m)) + 2 - i0_;
    nj_ = static_cast<int>(std::floor(box.north_m / spacing_m)) + 2 - j0_;
    spots_.resize(static_cast<std::size_t>(ni_) * nj_);
    for (int j = 0; j < nj_; ++j) {
      for (int i = 0; i < ni_; ++i) {
        std::uint64_t h = Mix64(seed ^ Mix64(static_cast<std::uint64_t>(i0_ + i) * 0x9E3779B9ULL +
                                             static_cast<std::uint64_t>(j0_ + j)));
        auto next_unit = [&h] {
          h = Mix64(h);
          return static_cast<double>(h >> 11) * 0x1.0p-53;
        };
        Spot& spot = spots_[static_cast<std::size_t>(j) * ni_ + i];
        if (next_unit() >= density) continue;
        // Centre inside its lattice cell and radius under half a cell: a spot never reaches past
        // the neighbouring cells, which is all that At() looks at.
        spot.east_offset_m = static_cast<float>((0.15 + 0.7 * next_unit()) * spacing_m);
        spot.north_offset_m = static_cast<float>((0.15 + 0.7 * next_unit()) * spacing_m);
        spot.radius_m = static_cast<float>((0.15 + 0.25 * next_unit()) * spacing_m);
        // Dark spots outnumber bright ones, as shadowed rocks and pits outnumber bright clasts.
        spot.contrast =
            static_cast<float>((next_unit() < 0.65 ? -1.0 : 0.7) * (0.6 + 0.4 * next_unit()));
      }
    }
  }

  // Signed contrast in [-1, 1]: negative on dark spots, positive on bright ones, 0 between.
  float At(double east_m, double north_m) const {
    const int ci = static_cast<int>(std::floor(east_m / spacing_m_)) - i0_;
    const int cj = static_cast<int>(std::floor(north_m / spacing_m_)) - j0_;
    float value = 0.0F;
    for (int j = std::max(0, cj - 1); j <= std::min(nj_ - 1, cj + 1); ++j) {
      for (int i = std::max(0, ci - 1); i <= std::min(ni_ - 1, ci + 1); ++i) {
        const Spot& spot = spots_[static_cast<std::size_t>(j) * ni_ + i];
        if (spot.contrast == 0.0F) continue;
        const double de = east_m - ((i0_ + i) * spacing_m_ + spot.east_offset_m);
        const double dn = north_m - ((j0_ + j) * spacing_m_ + spot.north_offset_m);
        const double r2 = de * de + dn * dn;
        const double outer = spot.radius_m;
        if (r2 >= outer * outer) continue;
        value += spot.contrast *
                 static_cast<float>(1.0 - SmoothStep(0.55 * outer, outer, std::sqrt(r2)));
      }
    }
    return std::clamp(value, -1.0F, 1.0F);
  }

 private:
  struct Spot {
    float east_offset_m = 0.0F, north_offset_m = 0.0F;  // from the lattice cell's SW corner
    float radius_m = 0.0F;
    float contrast = 0.0F;  // 0: no spot in this lattice cell
  };
  double spacing_m_;
  int i0_ = 0, j0_ = 0, ni_ = 0, nj_ = 0;
  std::vector<Spot> spots_;
};

// Visits every cell whose centre falls in the box (and a rim just outside it), with the centre.
template <class F>
void ForEachCell(const Terrain& terrain, const Box& box, F&& visit) {
  const double res = terrain.resolution_m();
  const int c0 = std::max(0, static_cast<int>(std::floor((box.west_m - terrain.west_m()) / res)));
  const int c1 = std::min(terrain.cols() - 1,
                          static_cast<int>(std::ceil((box.east_m - terrain.west_m()) / res)));
  const int r0 = std::max(0, static_cast<int>(std::floor((terrain.north_m() - box.north_m) / res)));
  const int r1 = std::min(terrain.rows() - 1,
                          static_cast<int>(std::ceil((terrain.north_m() - box.south_m) / res)));
  for (int row = r0; row <= r1; ++row) {
    const double n = terrain.north_m() - (row + 0.5) * res;
    for (int col = c0; col <= c1; ++col) {
      visit(col, row, terrain.west_m() + (col + 0.5) * res, n);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Styles: the same geology in different colours.

struct Palette {
  Colour plains;
  Colour lake;
  float lake_shore_delta;  // shallow margins: brighter over a dark liquid, darker on a bright playa
  Colour dune;             // the dune ridges themselves
  Colour interdune;        // the corridors between them
  Colour channel;
  Colour flow_bright;
  Colour flow_dark;
  Colour crater_floor;
  Colour crater_rim;
  bool east_west_dunes;  // Titan's equatorial dunes follow the prevailing westerlies
};

// Titan through the methane windows: grey-brown organics, black liquid-methane lakes, dark
// organic sand dunes on brighter interdunes, bright water-ice flows.
constexpr Palette kTitanPalette{
    .plains = {0.27F, 0.31F, 0.36F},
    .lake = {0.040F, 0.045F, 0.050F},
    .lake_shore_delta = 0.03F,
    .dune = {0.075F, 0.080F, 0.090F},
    .interdune = {0.36F, 0.37F, 0.38F},
    .channel = {0.12F, 0.13F, 0.15F},
    .flow_bright = {0.64F, 0.63F, 0.59F},
    .flow_dark = {0.27F, 0.28F, 0.29F},
    .crater_floor = {0.11F, 0.12F, 0.14F},
    .crater_rim = {0.50F, 0.52F, 0.55F},
    .east_west_dunes = true,
};

// The Mojave as an Earth analogue: tan alluvium, a white playa, pale sand dunes, grey washes,
// black basalt, a bright-rimmed crater.
constexpr Palette kMojavePalette{
    .plains = {0.46F, 0.57F, 0.68F},
    .lake = {0.80F, 0.84F, 0.86F},
    .lake_shore_delta = -0.06F,
    .dune = {0.66F, 0.79F, 0.90F},
    .interdune = {0.44F, 0.53F, 0.62F},
    .channel = {0.29F, 0.35F, 0.39F},
    .flow_bright = {0.17F, 0.20F, 0.26F},
    .flow_dark = {0.07F, 0.075F, 0.08F},
    .crater_floor = {0.34F, 0.40F, 0.46F},
    .crater_rim = {0.64F, 0.72F, 0.80F},
    .east_west_dunes = false,
};

void SetAlbedo(Terrain& terrain, int col, int row, const Colour& colour, double factor,
               double offset = 0.0) {
  for (int b = 0; b < 3; ++b) {
    terrain.albedo(col, row, b) =
        static_cast<float>(std::clamp(colour[b] * factor + offset, 0.0, 1.0));
  }
}

// ---------------------------------------------------------------------------------------------
// Layout: where each unit goes, drawn from the seed.

struct DuneField {
  Vec2 centre;
  double half_length_m;    // along the crests
  double half_width_m;     // across them
  double crest_angle_rad;  // crest direction, counter-clockwise from east
  double wavelength_m;
  double height_m;
};

struct Lobe {
  Vec2 centre;
  Vec2 axis;  // unit, along the lobe's length
  double half_length_m;
  double half_width_m;
};

struct Flow {
  Vec2 vent;
  double radius_m;
  double thickness_m;
  std::vector<Lobe> lobes;
};

struct Crater {
  Vec2 centre;
  double radius_m;  // to the rim crest
  double depth_m;
  double rim_height_m;
};

struct Lake {
  Vec2 centre;
  double radius_m;
  double basin_depth_m;
  double level_m = 0.0;  // set once the basin is carved
};

struct Channel {
  std::vector<Vec2> points;  // from the source down to the mouth
  double width_m;
  double depth_m;
};

struct Layout {
  std::vector<DuneField> dunes;
  std::vector<Lake> lakes;
  std::vector<Flow> flows;
  std::vector<Crater> craters;
  std::vector<Channel> channels;
};

struct Disc {
  Vec2 centre;
  double radius_m;
};

// Drops non-overlapping discs on the map by rejection sampling, shrinking a disc that finds no
// room so that the first of each unit always lands (the guarantee that every unit is present).
class Placer {
 public:
  Placer(double half_extent_m, double gap_m, Rng* rng)
      : half_extent_m_(half_extent_m), gap_m_(gap_m), rng_(rng) {}

  std::optional<Disc> Place(double radius_m, double min_radius_m) {
    for (double r = radius_m; r >= min_radius_m; r *= 0.85) {
      if (r >= half_extent_m_) continue;
      for (int attempt = 0; attempt < 150; ++attempt) {
        const Vec2 c(rng_->Uniform(-half_extent_m_ + r, half_extent_m_ - r),
                     rng_->Uniform(-half_extent_m_ + r, half_extent_m_ - r));
        if (IsClear(c, r)) {
          discs_.push_back({c, r});
          return discs_.back();
        }
      }
    }
    return std::nullopt;
  }

  bool IsClear(const Vec2& centre, double radius_m) const {
    for (const Disc& d : discs_) {
      if ((d.centre - centre).norm() < d.radius_m + radius_m + gap_m_) return false;
    }
    return true;
  }

 private:
  double half_extent_m_;
  double gap_m_;
  Rng* rng_;
  std::vector<Disc> discs_;
};

// How far each body reaches beyond its nominal radius, for placement.
constexpr double kLakeReach = 2.3;  // basin out to 1.6 radii plus the shoreline warp
constexpr double kDuneReach = 1.15;
constexpr double kFlowReach = 1.2;
constexpr double kCraterReach = 1.25;

Vec2 Rotate(const Vec2& v, double angle_rad) {
  const double c = std::cos(angle_rad);
  const double s = std::sin(angle_rad);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

// A meandering path that always makes progress toward `mouth`: the heading swings sinusoidally
// around the bearing to the mouth (meanders) plus a slow random drift, both bounded below 90
// degrees so the walk cannot stall or loop.
std::vector<Vec2> MeanderPath(const Vec2& source, const Vec2& mouth, double step_m,
                              double meander_wavelength_m, Rng& rng) {
  std::vector<Vec2> points{source};
  const double amplitude_rad = rng.Uniform(0.35, 0.6);
  const double phase = rng.Uniform(0.0, 2.0 * kPi);
  double drift_rad = 0.0;
  double travelled_m = 0.0;
  Vec2 p = source;
  const int max_steps = static_cast<int>(3.0 * (mouth - source).norm() / step_m) + 8;
  for (int i = 0; i < max_steps && (mouth - p).norm() > 1.5 * step_m; ++i) {
    const Vec2 to_mouth = mouth - p;
    drift_rad = std::clamp(drift_rad + rng.Normal(0.0, 0.08), -0.55, 0.55);
    const double heading =
        std::atan2(to_mouth.y(), to_mouth.x()) +
        amplitude_rad * std::sin(2.0 * kPi * travelled_m / meander_wavelength_m + phase) +
        drift_rad;
    p += step_m * Vec2(std::cos(heading), std::sin(heading));
    travelled_m += step_m;
    points.push_back(p);
  }
  points.push_back(mouth);
  return points;
}

Vec2 ClampInto(const Vec2& p, double half_extent_m) {
  return {std::clamp(p.x(), -half_extent_m, half_extent_m),
          std::clamp(p.y(), -half_extent_m, half_extent_m)};
}

double PathLength(const std::vector<Vec2>& points) {
  double length = 0.0;
  for (std::size_t i = 1; i < points.size(); ++i) length += (points[i] - points[i - 1]).norm();
  return length;
}

// Tributaries join `parent` from upstream at acute angles, each carrying its own smaller ones:
// the dendritic pattern of rain-fed drainage.
void AddTributaries(const Channel& parent, int levels_left, double half_extent_m, double scale,
                    double min_width_m, double step_m, Rng& rng, std::vector<Channel>* out) {
  if (levels_left <= 0 || parent.points.size() < 8) return;
  const double parent_length_m = PathLength(parent.points);
  // Arc length from the source of each point.
  std::vector<double> arc(parent.points.size(), 0.0);
  for (std::size_t i = 1; i < arc.size(); ++i) {
    arc[i] = arc[i - 1] + (parent.points[i] - parent.points[i - 1]).norm();
  }
  double side = rng.Bernoulli(0.5) ? 1.0 : -1.0;
  double next_m = parent_length_m * rng.Uniform(0.12, 0.25);
  const double spacing_m = std::max(4.0 * parent.width_m, 200.0 * scale);
  for (std::size_t i = 2; i < parent.points.size() && arc[i] < 0.75 * parent_length_m; ++i) {
    if (arc[i] < next_m) continue;
    next_m = arc[i] + spacing_m * rng.Uniform(0.7, 1.3);
    const Vec2 junction = parent.points[i];
    Vec2 upstream = parent.points[i - 2] - junction;
    if (upstream.norm() < 1e-9) continue;
    upstream.normalize();
    const double angle = side * DegToRad(rng.Uniform(30.0, 60.0));
    side = -side;
    const double length_m = (parent_length_m - arc[i]) * rng.Uniform(0.35, 0.6) + 4.0 * step_m;
    const Vec2 source = ClampInto(junction + length_m * Rotate(upstream, angle), half_extent_m);
    if ((source - junction).norm() < 6.0 * step_m) continue;
    Channel tributary;
    tributary.width_m = std::max(min_width_m, 0.6 * parent.width_m);
    tributary.depth_m = std::max(0.4, 0.7 * parent.depth_m);
    tributary.points = MeanderPath(source, junction, step_m, 12.0 * tributary.width_m, rng);
    out->push_back(tributary);
    AddTributaries(tributary, levels_left - 1, half_extent_m, scale, min_width_m, step_m, rng, out);
  }
}

Layout MakeLayout(const Palette& palette, double half_extent_m, double resolution_m, Rng& rng) {
  Layout layout;
  const double extent_m = 2.0 * half_extent_m;
  // Units are sized for a 4 km map and shrink with smaller ones; a larger map gets both larger
  // units (with the square root of its size) and more of them, covering the same fraction.
  const double size_ratio = extent_m / 4000.0;
  const double scale = size_ratio <= 1.0 ? size_ratio : std::sqrt(size_ratio);
  const int copies =
      std::clamp(static_cast<int>(std::lround(size_ratio * size_ratio / (scale * scale))), 1, 16);
  Placer placer(half_extent_m, 0.02 * extent_m, &rng);
  const double res = resolution_m;

  for (int i = 0; i < copies; ++i) {
    const double half_length = rng.Uniform(700.0, 900.0) * scale;
    const double wanted = kDuneReach * half_length;
    const auto disc = placer.Place(wanted, 0.3 * wanted);
    if (!disc) break;
    const double shrink = disc->radius_m / wanted;
    DuneField field;
    field.centre = disc->centre;
    field.half_length_m = half_length * shrink;
    field.half_width_m = field.half_length_m * rng.Uniform(0.45, 0.6);
    const double crest_heading_deg =
        palette.east_west_dunes ? 90.0 + rng.Uniform(-15.0, 15.0) : rng.Uniform(0.0, 180.0);
    field.crest_angle_rad = DegToRad(90.0 - crest_heading_deg);
    field.wavelength_m =
        std::clamp(field.half_length_m / 12.0, 8.0 * res, std::max(8.0 * res, 60.0));
    field.height_m = 0.13 * field.wavelength_m;
    layout.dunes.push_back(field);
  }

  for (int i = 0; i < copies; ++i) {
    const double radius = rng.Uniform(250.0, 340.0) * scale;
    const double wanted = kLakeReach * radius;
    const auto disc = placer.Place(wanted, 0.3 * wanted);
    if (!disc) break;
    Lake lake;
    lake.centre = disc->centre;
    lake.radius_m = disc->radius_m / kLakeReach;
    lake.basin_depth_m = 0.0;  // set from the relief by the caller
    layout.lakes.push_back(lake);
  }

  for (int i = 0; i < copies; ++i) {
    const double radius = rng.Uniform(380.0, 500.0) * scale;
    const double wanted = kFlowReach * radius;
    const auto disc = placer.Place(wanted, 0.3 * wanted);
    if (!disc) break;
    Flow flow;
    flow.vent = disc->centre;
    flow.radius_m = disc->radius_m / kFlowReach;
    flow.thickness_m = std::clamp(0.02 * flow.radius_m + 3.0, 2.0, 15.0);
    // A shield around the vent and lobes radiating from it, the first one the longest.
    flow.lobes.push_back({flow.vent, Vec2(1.0, 0.0), 0.3 * flow.radius_m, 0.3 * flow.radius_m});
    const int lobes = rng.UniformInt(5, 7);
    const double base_angle = rng.Uniform(0.0, 2.0 * kPi);
    for (int k = 0; k < lobes; ++k) {
      const double angle = base_angle + 2.0 * kPi * k / lobes + rng.Uniform(-0.35, 0.35);
      const Vec2 axis(std::cos(angle), std::sin(angle));
      const double length = flow.radius_m * (k == 0 ? 0.95 : rng.Uniform(0.5, 0.9));
      Lobe lobe;
      lobe.axis = axis;
      lobe.half_length_m = 0.5 * length;
      lobe.half_width_m = lobe.half_length_m * rng.Uniform(0.4, 0.7);
      lobe.centre = flow.vent + axis * (0.5 * length);
      flow.lobes.push_back(lobe);
    }
    layout.flows.push_back(flow);
  }

  const double crater_max_m = 170.0 * scale;
  const double crater_min_m = std::min(crater_max_m, std::max(25.0 * scale, 5.0 * res));
  const int crater_count = std::min(64, 4 * copies + rng.UniformInt(0, 3));
  for (int i = 0; i < crater_count; ++i) {
    // One large crater, then a steep size distribution of small ones, as on real surfaces.
    const double u = rng.Uniform(0.0, 1.0);
    const double radius = i == 0 ? crater_max_m * rng.Uniform(0.6, 1.0)
                                 : crater_min_m * std::pow(crater_max_m / crater_min_m, u * u);
    const double wanted = kCraterReach * radius;
    const double min_radius = i == 0 ? 0.2 * wanted : wanted;
    const auto disc = placer.Place(wanted, min_radius);
    if (!disc) continue;
    Crater crater;
    crater.centre = disc->centre;
    crater.radius_m = disc->radius_m / kCraterReach;
    crater.depth_m = 0.15 * crater.radius_m;
    crater.rim_height_m = 0.04 * crater.radius_m;
    layout.craters.push_back(crater);
  }

  // Drainage: two or three trunk channels run into every lake, from sources out on the plains.
  const double min_width_m = 2.0 * res;
  const double step_m = std::max(2.0 * res, 4.0);
  for (const Lake& lake : layout.lakes) {
    const int trunks = rng.UniformInt(2, 3);
    const double base_angle = rng.Uniform(0.0, 2.0 * kPi);
    for (int k = 0; k < trunks; ++k) {
      const double reach_m = kLakeReach * lake.radius_m;
      const double length_m = rng.Uniform(500.0, 900.0) * scale;
      // Prefer a source in open plains: try directions around the nominal one.
      Vec2 best_source = lake.centre;
      double best_score = -1e300;
      for (int attempt = 0; attempt < 12; ++attempt) {
        const double angle = base_angle + 2.0 * kPi * k / trunks + rng.Uniform(-0.5, 0.5);
        const Vec2 dir(std::cos(angle), std::sin(angle));
        const Vec2 source =
            ClampInto(lake.centre + (reach_m + length_m) * dir, 0.97 * half_extent_m);
        const Vec2 middle = lake.centre + (reach_m + 0.5 * length_m) * dir;
        const double score = (source - lake.centre).norm() +
                             (placer.IsClear(source, 0.0) ? 1e6 : 0.0) +
                             (placer.IsClear(middle, 0.0) ? 5e5 : 0.0);
        if (score > best_score) {
          best_score = score;
          best_source = source;
        }
      }
      Channel trunk;
      trunk.width_m = std::max(min_width_m, rng.Uniform(12.0, 16.0) * scale);
      trunk.depth_m = std::max(0.5, 0.15 * trunk.width_m + 0.5);
      trunk.points = MeanderPath(best_source, lake.centre, step_m, 12.0 * trunk.width_m, rng);
      layout.channels.push_back(trunk);
      AddTributaries(trunk, 2, half_extent_m, scale, min_width_m, step_m, rng, &layout.channels);
    }
  }
  return layout;
}

// ---------------------------------------------------------------------------------------------
// Painting each unit into the grid: elevation, unit and albedo together.

struct Seeds {
  std::uint64_t base;
  std::uint64_t Of(std::uint64_t salt) const { return Mix64(base ^ Mix64(salt)); }
};

void PaintDunes(Terrain& t, const DuneField& field, const Palette& palette, const Seeds& seeds,
                int index) {
  const double reach_m = kDuneReach * field.half_length_m;
  const Box box = Box::Around(field.centre, reach_m);
  const double crest_rad = field.crest_angle_rad;
  const Vec2 along(std::cos(crest_rad), std::sin(crest_rad));
  const Vec2 across(-along.y(), along.x());
  const double lambda = field.wavelength_m;
  const std::uint64_t salt = 0xD00E0000ULL + static_cast<std::uint64_t>(index);
  const Fbm edge(seeds.Of(salt + 1), box, 0.4 * field.half_width_m, 0.05 * field.half_width_m, 0.5,
                 3);
  // Crest sinuosity varies slowly along the crests and fast across them; the crests stay long.
  const ValueNoise meander(seeds.Of(salt + 2), box, 6.0 * lambda, 1.5 * lambda, crest_rad);
  const ValueNoise amplitude(seeds.Of(salt + 3), box, 4.0 * lambda, 1.0 * lambda, crest_rad);
  const Fbm sand(seeds.Of(salt + 4), box, 0.25 * lambda, 2.0 * t.resolution_m(), 0.6, 3);
  const std::uint64_t grain_seed = seeds.Of(salt + 5);
  ForEachCell(t, box, [&](int col, int row, double e, double n) {
    const Vec2 d = Vec2(e, n) - field.centre;
    const double u = d.dot(along) / field.half_length_m;
    const double v = d.dot(across) / field.half_width_m;
    const double q = std::sqrt(u * u + v * v) + 0.12 * edge.At(e, n);
    if (q >= 1.0) return;
    if (t.unit(col, row) != TerrainUnit::kPlains) return;
    const double phase_cycles = d.dot(across) / lambda + 0.45 * meander.At(e, n);
    // A skewed cosine: gentle stoss slopes and steeper lee faces, like real linear dunes.
    const double skewed = 2.0 * kPi * phase_cycles;
    const double ridge = 0.5 + 0.5 * std::cos(skewed + 0.6 * std::sin(skewed));
    const double strength = 0.7 + 0.3 * amplitude.At(e, n);
    const double elevation_fade = SmoothStep(1.0, 0.8, q);
    t.elevation(col, row) +=
        static_cast<float>(field.height_m * strength * elevation_fade * ridge * ridge);
    const double on_dune = SmoothStep(0.06, 0.36, ridge * strength + 0.15 * (1.0 - strength));
    const double texture = 1.0 + 0.05 * sand.At(e, n) + 0.03 * Grain(grain_seed, col, row);
    const double colour_fade = SmoothStep(1.0, 0.92, q);
    for (int b = 0; b < 3; ++b) {
      const double dune = Lerp(palette.interdune[b], palette.dune[b], on_dune) * texture;
      t.albedo(col, row, b) =
          static_cast<float>(std::clamp(Lerp(t.albedo(col, row, b), dune, colour_fade), 0.0, 1.0));
    }
    t.unit(col, row) = TerrainUnit::kDunes;
  });
}

void PaintFlow(Terrain& t, const Flow& flow, const Palette& palette, const Seeds& seeds,
               int index) {
  const double reach_m = kFlowReach * flow.radius_m;
  const Box box = Box::Around(flow.vent, reach_m);
  const std::uint64_t salt = 0xF1030000ULL + static_cast<std::uint64_t>(index);
  const double res = t.resolution_m();
  const Fbm margin(seeds.Of(salt + 1), box, 0.2 * flow.radius_m, 0.03 * flow.radius_m, 0.55, 3);
  const Fbm blotch(seeds.Of(salt + 2), box, 24.0, 2.0 * res, 0.65, 4);
  const Fbm hummock(seeds.Of(salt + 3), box, 30.0, 2.0 * res, 0.5, 3);
  const std::uint64_t grain_seed = seeds.Of(salt + 4);
  // Pressure ridges parallel to the flow fronts every few tens of metres.
  const double ridge_spacing_m = std::max(6.0 * res, 0.05 * flow.radius_m);
  ForEachCell(t, box, [&](int col, int row, double e, double n) {
    const Vec2 p(e, n);
    double inside = -1e9;  // 1 at a lobe's centre, 0 on its outline
    for (const Lobe& lobe : flow.lobes) {
      const Vec2 d = p - lobe.centre;
      const double a = d.dot(lobe.axis) / lobe.half_length_m;
      const double c = (d.x() * -lobe.axis.y() + d.y() * lobe.axis.x()) / lobe.half_width_m;
      inside = std::max(inside, 1.0 - std::sqrt(a * a + c * c));
    }
    inside += 0.22 * margin.At(e, n);
    if (inside <= 0.0) return;
    if (t.unit(col, row) != TerrainUnit::kPlains) return;
    const double front = SmoothStep(0.0, 0.12, inside);
    const double ridges = std::cos(2.0 * kPi * inside * flow.radius_m / ridge_spacing_m);
    t.elevation(col, row) += static_cast<float>(
        flow.thickness_m * front * (1.0 + 0.12 * hummock.At(e, n)) + 0.3 * ridges * front);
    const double bright = SmoothStep(-0.12, 0.12, blotch.At(e, n));
    const double texture = 1.0 + 0.08 * ridges + 0.07 * Grain(grain_seed, col, row);
    for (int b = 0; b < 3; ++b) {
      t.albedo(col, row, b) = static_cast<float>(std::clamp(
          Lerp(palette.flow_dark[b], palette.flow_bright[b], bright) * texture, 0.0, 1.0));
    }
    t.unit(col, row) = TerrainUnit::kCryovolcanicFlow;
  });
}

void PaintCrater(Terrain& t, const Crater& crater, const Palette& palette, const Seeds& seeds,
                 int index) {
  // The ejecta raise the ground out to 3 radii; the unit itself ends just past the rim crest.
  const Box box = Box::Around(crater.centre, 3.0 * crater.radius_m);
  const std::uint64_t salt = 0xC4A70000ULL + static_cast<std::uint64_t>(index);
  const double res = t.resolution_m();
  const Fbm wobble(seeds.Of(salt + 1), box, 0.5 * crater.radius_m, 0.1 * crater.radius_m, 0.5, 2);
  const Fbm rubble(seeds.Of(salt + 2), box, 12.0, 2.0 * res, 0.6, 3);
  const std::uint64_t grain_seed = seeds.Of(salt + 3);
  const double depth = crater.depth_m;
  const double rim = crater.rim_height_m;
  ForEachCell(t, box, [&](int col, int row, double e, double n) {
    const double r = (Vec2(e, n) - crater.centre).norm() / crater.radius_m + 0.04 * wobble.At(e, n);
    if (r >= 3.0) return;
    const TerrainUnit unit = t.unit(col, row);
    if (unit != TerrainUnit::kPlains && unit != TerrainUnit::kCrater) return;
    // Parabolic bowl to the rim crest, then an ejecta blanket falling off as r^-3.
    const double dz = r < 1.0 ? -depth + (depth + rim) * r * r
                              : rim * (1.0 / (r * r * r) - 1.0 / 27.0) / (1.0 - 1.0 / 27.0);
    t.elevation(col, row) += static_cast<float>(dz);
    if (r >= 1.1) return;
    const double wall = SmoothStep(0.75, 0.98, r);
    const double outer = r > 1.0 ? 1.0 - 0.1 * (r - 1.0) / 0.1 : 1.0;
    const double texture =
        (1.0 + (0.03 + 0.05 * wall) * Grain(grain_seed, col, row) + 0.05 * rubble.At(e, n)) * outer;
    for (int b = 0; b < 3; ++b) {
      t.albedo(col, row, b) = static_cast<float>(std::clamp(
          Lerp(palette.crater_floor[b], palette.crater_rim[b], wall) * texture, 0.0, 1.0));
    }
    t.unit(col, row) = TerrainUnit::kCrater;
  });
}

constexpr double kShoreWarp = 0.9;  // radii; with the fBm's spread, bays of a third of a radius

struct LakeShape {
  const Lake& lake;
  const Fbm& shore;
  // Distance from the centre in radii, warped so the shoreline has bays and headlands.
  double Distance(double e, double n) const {
    return (Vec2(e, n) - lake.centre).norm() / lake.radius_m + kShoreWarp * shore.At(e, n);
  }
};

constexpr double kBasinOuter = 1.6;  // radii at which the basin meets the plains
constexpr double kLakeMaxExtent = 1.2;

void CarveLakeBasin(Terrain& t, const LakeShape& shape) {
  const Box box = Box::Around(shape.lake.centre, kLakeReach * shape.lake.radius_m);
  ForEachCell(t, box, [&](int col, int row, double e, double n) {
    const double d = shape.Distance(e, n);
    if (d >= kBasinOuter) return;
    t.elevation(col, row) -=
        static_cast<float>(shape.lake.basin_depth_m * (1.0 - SmoothStep(1.0, kBasinOuter, d)));
  });
}

void FillLake(Terrain& t, const LakeShape& shape, const Palette& palette, const Seeds& seeds,
              int index) {
  const Lake& lake = shape.lake;
  const Box box = Box::Around(lake.centre, kLakeReach * lake.radius_m);
  const std::uint64_t salt = 0x1A4E0000ULL + static_cast<std::uint64_t>(index);
  const ValueNoise ripple(seeds.Of(salt + 1), box, 90.0, 90.0, 0.3);
  const auto level = static_cast<float>(lake.level_m);
  ForEachCell(t, box, [&](int col, int row, double e, double n) {
    const double d = shape.Distance(e, n);
    if (d >= kBasinOuter) return;
    const TerrainUnit unit = t.unit(col, row);
    if (unit != TerrainUnit::kPlains && unit != TerrainUnit::kChannel) return;
    const float ground = t.elevation(col, row);
    if (d < kLakeMaxExtent && ground < level) {
      // Flat liquid (or dry playa) surface, a touch different over the shallow margins.
      const double shallow = std::exp(-(level - ground) / 1.5);
      t.elevation(col, row) = level;
      SetAlbedo(t, col, row, palette.lake, 1.0 + 0.012 * ripple.At(e, n),
                palette.lake_shore_delta * shallow);
      t.unit(col, row) = TerrainUnit::kLake;
    } else if (ground < level + 0.05F) {
      // A sill: no dry ground in the basin lies below the liquid it would otherwise hold.
      t.elevation(col, row) = level + 0.05F;
    }
  });
}

// Distance from p to segment ab and the fraction along it of the closest point.
double SegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b, double* fraction) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double f = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  *fraction = f;
  return (p - (a + f * ab)).norm();
}

void PaintChannel(Terrain& t, const Channel& channel, const Palette& palette, const Fbm& bars,
                  std::uint64_t grain_seed) {
  const std::vector<Vec2>& pts = channel.points;
  if (pts.size() < 2) return;
  // The bed only ever descends toward the mouth, so every channel drains into its lake.
  std::vector<double> bed(pts.size());
  double lowest = 1e300;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    lowest = std::min(lowest, t.ElevationAt(pts[i].x(), pts[i].y()) - channel.depth_m);
    bed[i] = lowest;
  }
  const double half_width = 0.5 * channel.width_m;
  const double bank = channel.width_m;  // the carve reaches one width out: soft banks
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const Vec2& a = pts[i];
    const Vec2& b = pts[i + 1];
    const Box box{std::min(a.x(), b.x()) - bank, std::min(a.y(), b.y()) - bank,
                  std::max(a.x(), b.x()) + bank, std::max(a.y(), b.y()) + bank};
    ForEachCell(t, box, [&](int col, int row, double e, double n) {
      double f = 0.0;
      const double s = SegmentDistance(Vec2(e, n), a, b, &f);
      if (s >= bank) return;
      const TerrainUnit unit = t.unit(col, row);
      if (unit != TerrainUnit::kPlains && unit != TerrainUnit::kChannel) return;
      const double floor = Lerp(bed[i], bed[i + 1], f);
      const double x = s / half_width;
      const auto target = static_cast<float>(floor + channel.depth_m * x * x);
      t.elevation(col, row) = std::min(t.elevation(col, row), target);
      if (s >= half_width || unit == TerrainUnit::kChannel) return;
      SetAlbedo(t, col, row, palette.channel,
                1.0 + 0.14 * bars.At(e, n) + 0.05 * Grain(grain_seed, col, row));
      t.unit(col, row) = TerrainUnit::kChannel;
    });
  }
}

Status ValidateSpec(const TerrainSpec& spec, const std::string& source) {
  if (spec.style != "titan" && spec.style != "mojave") {
    return Fail(source + ": terrain.style: expected 'titan' or 'mojave', got '" + spec.style + "'");
  }
  if (!std::isfinite(spec.extent_m) || spec.extent_m <= 0.0) {
    return Fail(source + ": terrain.extent_m: expected a map size in metres > 0, got " +
                std::to_string(spec.extent_m));
  }
  if (!std::isfinite(spec.resolution_m) || spec.resolution_m <= 0.0) {
    return Fail(source + ": terrain.resolution_m: expected metres per cell > 0, got " +
                std::to_string(spec.resolution_m));
  }
  const double per_side = std::round(spec.extent_m / spec.resolution_m);
  if (per_side < 1.0 || per_side > kMaxCellsPerSide) {
    return Fail(source + ": terrain.resolution_m: extent_m / resolution_m gives " +
                std::to_string(static_cast<long long>(per_side)) +
                " cells per side; expected 1 to 8192");
  }
  if (!std::isfinite(spec.relief_m) || spec.relief_m < 0.0) {
    return Fail(source + ": terrain.relief_m: expected an elevation range in metres >= 0, got " +
                std::to_string(spec.relief_m));
  }
  if (!std::isfinite(spec.base_elevation_m)) {
    return Fail(source + ": terrain.base_elevation_m: expected a finite height in metres");
  }
  return Ok();
}

}  // namespace

Result<Terrain> GenerateTerrain(const TerrainSpec& spec, const LocalFrame& frame,
                                const std::string& source_name) {
  if (Status valid = ValidateSpec(spec, source_name); !valid) {
    return tl::unexpected(valid.error());
  }
  const Palette& palette = spec.style == "mojave" ? kMojavePalette : kTitanPalette;
  const double res = spec.resolution_m;
  const int cells = static_cast<int>(std::round(spec.extent_m / res));
  const double half_extent_m = 0.5 * cells * res;
  Terrain t(frame, -half_extent_m, half_extent_m, res, cells, cells, 3);
  const Box map{-half_extent_m, -half_extent_m, half_extent_m, half_extent_m};
  const Seeds seeds{Mix64(spec.seed ^ 0x7E5A1A5ULL)};

  // Plains everywhere first: relief, and a low-contrast mottled texture at several scales.
  {
    const Fbm relief(seeds.Of(1), map, std::max(1600.0, 4.0 * res), std::max(40.0, 4.0 * res), 0.5,
                     7);
    const Fbm mottle(seeds.Of(2), map, 160.0, 3.0 * res, 0.7, 5);
    const ValueNoise tint(seeds.Of(3), map, 700.0, 700.0, 0.2);
    // Scattered pebble-sized dark and bright spots: the corners image-motion estimation tracks.
    const SpotField spots(seeds.Of(7), map, std::max(8.0, 4.0 * res), 0.35);
    const std::uint64_t grain_seed = seeds.Of(4);
    const double relief_gain = kReliefScale * spec.relief_m;
    // Elevations are ENU z: heights above the frame origin's tangent plane.
    const double base_z_m = spec.base_elevation_m - frame.origin().alt_m;
    for (int row = 0; row < cells; ++row) {
      const double n = half_extent_m - (row + 0.5) * res;
      float* z = &t.elevation(0, row);
      float* a = &t.albedo(0, row, 0);
      for (int col = 0; col < cells; ++col) {
        const double e = -half_extent_m + (col + 0.5) * res;
        z[col] = static_cast<float>(base_z_m + relief_gain * relief.At(e, n));
        const float f = 1.0F + 0.28F * mottle.At(e, n) + 0.08F * tint.At(e, n) +
                        0.025F * Grain(grain_seed, col, row) + 0.22F * spots.At(e, n);
        for (int b = 0; b < 3; ++b) {
          a[3 * col + b] = std::clamp(palette.plains[b] * f, 0.0F, 1.0F);
        }
      }
    }
  }

  // Units that do not fit a map this small (a few cells across) are left out.
  if (cells < 24) return t;
  Rng rng = Rng(spec.seed).Fork("terrain/layout");
  Layout layout = MakeLayout(palette, half_extent_m, res, rng);

  for (std::size_t i = 0; i < layout.dunes.size(); ++i) {
    PaintDunes(t, layout.dunes[i], palette, seeds, static_cast<int>(i));
  }
  for (std::size_t i = 0; i < layout.flows.size(); ++i) {
    PaintFlow(t, layout.flows[i], palette, seeds, static_cast<int>(i));
  }
  for (std::size_t i = 0; i < layout.craters.size(); ++i) {
    PaintCrater(t, layout.craters[i], palette, seeds, static_cast<int>(i));
  }

  // Lakes: carve the basins, let the channels cut down into them, then fill each to a level
  // halfway up its basin so the shoreline follows the relief's contours.
  std::vector<Fbm> shores;
  shores.reserve(layout.lakes.size());
  for (std::size_t i = 0; i < layout.lakes.size(); ++i) {
    Lake& lake = layout.lakes[i];
    lake.basin_depth_m = 0.4 * spec.relief_m + 3.0;
    shores.emplace_back(seeds.Of(0x540E0000ULL + i),
                        Box::Around(lake.centre, kLakeReach * lake.radius_m), 0.8 * lake.radius_m,
                        0.05 * lake.radius_m, 0.55, 5);
    CarveLakeBasin(t, LakeShape{lake, shores[i]});
    lake.level_m = t.ElevationAt(lake.centre.x(), lake.centre.y()) + 0.5 * lake.basin_depth_m;
  }
  {
    const Fbm bars(seeds.Of(5), map, 10.0, 2.0 * res, 0.6, 3);
    const std::uint64_t grain_seed = seeds.Of(6);
    for (const Channel& channel : layout.channels) {
      PaintChannel(t, channel, palette, bars, grain_seed);
    }
  }
  for (std::size_t i = 0; i < layout.lakes.size(); ++i) {
    FillLake(t, LakeShape{layout.lakes[i], shores[i]}, palette, seeds, static_cast<int>(i));
  }
  return t;
}

}  // namespace aeroasis
