#include "aeroasis/analysis/site_selection.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "aeroasis/core/pose.hpp"
#include "surface_chord.hpp"

namespace aeroasis {

const char* SiteRequestKindName(SiteRequestKind kind) {
  switch (kind) {
    case SiteRequestKind::kCloseUpImage:
      return "close_up_image";
    case SiteRequestKind::kLowAltitudeSurvey:
      return "low_altitude_survey";
    case SiteRequestKind::kSondeDrop:
      return "sonde_drop";
  }
  return "unknown";
}

const ParameterTable<SiteSelectionOptions>& SiteSelectionOptions::Parameters() {
  static const ParameterTable<SiteSelectionOptions> table({
      {"min_match_score", &SiteSelectionOptions::min_match_score, ParameterRange::Closed(0, 1), "",
       "weaker matches are ignored"},
      {"min_value", &SiteSelectionOptions::min_value, ParameterRange::Closed(0, 1), "",
       "match value = score * science_value; weaker ones are ignored"},
      {"cluster_radius_m", &SiteSelectionOptions::cluster_radius_m, ParameterRange::Closed(0, 1e7),
       "m", "matches whose regions come this close form one cluster (single linkage)"},
      {"min_support", &SiteSelectionOptions::min_support, ParameterRange::Closed(1, 1e9), "",
       "clusters with fewer matches are dropped"},
      {"survey_min_extent_m", &SiteSelectionOptions::survey_min_extent_m,
       ParameterRange::Closed(0, 1e7), "m",
       "a cluster wider than this asks for a low-altitude survey instead of a close-up"},
      {"sonde_min_value", &SiteSelectionOptions::sonde_min_value, ParameterRange::Closed(0, 1), "",
       "a compact cluster at least this valuable asks for a sonde drop"},
      {"max_requests", &SiteSelectionOptions::max_requests, ParameterRange::Closed(0, 1e6), "",
       "requests returned, best first"},
  });
  return table;
}

Status SiteSelectionOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

SiteSelectionOptions OnboardSiteSelectionOptions() {
  SiteSelectionOptions o;
  o.min_match_score = 0.8;
  o.min_value = 0.5;
  o.min_support = 3;
  return o;
}

std::vector<GroundMatch> GroundMatches(const SceneAnalysis& scene) {
  std::vector<GroundMatch> out;
  if (scene.image.bad_data) return out;
  for (const RegionAnalysis& r : scene.regions) {
    if (r.bad_data || r.matches.best < 0 || !r.ground || !r.ground->centroid_geo) continue;
    out.push_back(GroundMatch{*r.ground->centroid_geo, r.ground->area_m2, r.matches.best,
                              r.matches.best_score});
  }
  return out;
}

namespace {

// The radius of a disc of the region's ground area (0 when unknown).
double EquivalentRadiusM(double area_m2) { return area_m2 > 0 ? std::sqrt(area_m2 / kPi) : 0.0; }

}  // namespace

std::vector<ObservationRequest> SelectSites(const std::vector<GroundMatch>& matches,
                                            const SignatureSet& signatures, const Ellipsoid& body,
                                            const SiteSelectionOptions& options) {
  std::vector<ObservationRequest> requests;
  // Candidates: strong enough matches of science (not artefact) signatures.
  std::vector<std::size_t> cand;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const GroundMatch& m = matches[i];
    if (m.signature < 0 || static_cast<std::size_t>(m.signature) >= signatures.signatures.size()) {
      continue;
    }
    const Signature& s = signatures.signatures[static_cast<std::size_t>(m.signature)];
    if (s.artefact || m.score < options.min_match_score ||
        m.score * s.science_value < options.min_value) {
      continue;
    }
    cand.push_back(i);
  }
  // Single-linkage clusters per signature (union-find over pairs within the radius).
  std::vector<std::size_t> parent(cand.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&parent](std::size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  std::vector<Eigen::Vector3d> on_surface;
  on_surface.reserve(cand.size());
  for (const std::size_t i : cand)
    on_surface.push_back(SurfacePointCartesianM(matches[i].location, body));
  for (std::size_t a = 0; a < cand.size(); ++a) {
    for (std::size_t b = a + 1; b < cand.size(); ++b) {
      const GroundMatch& ma = matches[cand[a]];
      const GroundMatch& mb = matches[cand[b]];
      if (ma.signature != mb.signature) continue;
      // Regions are linked when their gap is within the radius: from high up one region spans
      // more ground than the radius, and the regions of one lake must still make one site.
      // Most pairs are kilometres apart: their chord tells so without the geodesic solver.
      if (SurfaceDistanceCertainlyExceeds(on_surface[a], on_surface[b],
                                          options.cluster_radius_m + EquivalentRadiusM(ma.area_m2) +
                                              EquivalentRadiusM(mb.area_m2))) {
        continue;
      }
      const double gap_m = SurfaceDistanceM(ma.location, mb.location, body) -
                           EquivalentRadiusM(ma.area_m2) - EquivalentRadiusM(mb.area_m2);
      if (gap_m <= options.cluster_radius_m) {
        parent[find(a)] = find(b);
      }
    }
  }
  std::vector<std::vector<std::size_t>> clusters(cand.size());
  for (std::size_t a = 0; a < cand.size(); ++a) clusters[find(a)].push_back(cand[a]);
  for (const std::vector<std::size_t>& members : clusters) {
    if (members.empty() || static_cast<int>(members.size()) < options.min_support) continue;
    const GroundMatch& first = matches[members.front()];
    const Signature& s = signatures.signatures[static_cast<std::size_t>(first.signature)];
    // Centroid in a local frame at the first member (weights: area, or 1 when unknown).
    const LocalFrame frame(first.location, body);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double wsum = 0, miss = 1, area = 0;
    for (const std::size_t i : members) {
      const GroundMatch& m = matches[i];
      const double w = m.area_m2 > 0 ? m.area_m2 : 1.0;
      sum += w * frame.ToEnu(m.location);
      wsum += w;
      area += m.area_m2;
      miss *= 1.0 - std::clamp(m.score * s.science_value, 0.0, 1.0);
    }
    ObservationRequest r;
    r.location = frame.ToGeo(sum / wsum);
    r.value = 1.0 - miss;
    r.signature = s.name;
    r.support = static_cast<int>(members.size());
    r.area_m2 = area;
    for (const std::size_t i : members) {
      r.extent_m = std::max(r.extent_m, SurfaceDistanceM(r.location, matches[i].location, body));
    }
    if (r.extent_m > options.survey_min_extent_m) {
      r.kind = SiteRequestKind::kLowAltitudeSurvey;
    } else if (r.value >= options.sonde_min_value) {
      r.kind = SiteRequestKind::kSondeDrop;
    } else {
      r.kind = SiteRequestKind::kCloseUpImage;
    }
    requests.push_back(r);
  }
  std::sort(
      requests.begin(), requests.end(),
      [](const ObservationRequest& a, const ObservationRequest& b) { return a.value > b.value; });
  if (requests.size() > static_cast<std::size_t>(options.max_requests)) {
    requests.resize(static_cast<std::size_t>(options.max_requests));
  }
  return requests;
}

}  // namespace aeroasis
