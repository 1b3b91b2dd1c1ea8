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

SiteSelector::SiteSelector(const SignatureSet& signatures, const Ellipsoid& body,
                           SiteSelectionOptions options)
    : signatures_(signatures), body_(body), options_(options) {}

std::size_t SiteSelector::Root(std::size_t a) const {
  while (parent_[a] != a) a = parent_[a] = parent_[parent_[a]];
  return a;
}

void SiteSelector::Add(const GroundMatch& m) {
  // Candidates: strong enough matches of science (not artefact) signatures.
  if (m.signature < 0 || static_cast<std::size_t>(m.signature) >= signatures_.signatures.size()) {
    return;
  }
  const Signature& s = signatures_.signatures[static_cast<std::size_t>(m.signature)];
  if (s.artefact || m.score < options_.min_match_score ||
      m.score * s.science_value < options_.min_value) {
    return;
  }
  const std::size_t a = candidates_.size();
  candidates_.push_back(m);
  on_surface_.push_back(SurfacePointCartesianM(m.location, body_));
  parent_.push_back(a);
  // Single linkage per signature (union-find): regions are linked when their gap is within the
  // radius, since from high up one region spans more ground than the radius, and the regions of
  // one lake must still make one site. Most pairs are kilometres apart: their chord tells so
  // without the geodesic solver.
  for (std::size_t b = 0; b < a; ++b) {
    const GroundMatch& mb = candidates_[b];
    if (mb.signature != m.signature || Root(a) == Root(b)) continue;
    const double reach_m =
        options_.cluster_radius_m + EquivalentRadiusM(m.area_m2) + EquivalentRadiusM(mb.area_m2);
    if (SurfaceDistanceCertainlyExceeds(on_surface_[a], on_surface_[b], reach_m)) continue;
    if (SurfaceDistanceM(m.location, mb.location, body_) <= reach_m) parent_[Root(a)] = Root(b);
  }
}

std::vector<ObservationRequest> SiteSelector::Select() const {
  // Members of each cluster in the order they were added; clusters in the order of their first.
  std::vector<std::vector<std::size_t>> clusters;
  std::vector<std::size_t> cluster_of_root(candidates_.size(), candidates_.size());
  for (std::size_t a = 0; a < candidates_.size(); ++a) {
    std::size_t& c = cluster_of_root[Root(a)];
    if (c == candidates_.size()) {
      c = clusters.size();
      clusters.emplace_back();
    }
    clusters[c].push_back(a);
  }
  std::vector<ObservationRequest> requests;
  for (const std::vector<std::size_t>& members : clusters) {
    if (static_cast<int>(members.size()) < options_.min_support) continue;
    const GroundMatch& first = candidates_[members.front()];
    const Signature& s = signatures_.signatures[static_cast<std::size_t>(first.signature)];
    // Centroid in a local frame at the first member (weights: area, or 1 when unknown).
    const LocalFrame frame(first.location, body_);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double wsum = 0, miss = 1, area = 0;
    for (const std::size_t i : members) {
      const GroundMatch& m = candidates_[i];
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
      r.extent_m =
          std::max(r.extent_m, SurfaceDistanceM(r.location, candidates_[i].location, body_));
    }
    if (r.extent_m > options_.survey_min_extent_m) {
      r.kind = SiteRequestKind::kLowAltitudeSurvey;
    } else if (r.value >= options_.sonde_min_value) {
      r.kind = SiteRequestKind::kSondeDrop;
    } else {
      r.kind = SiteRequestKind::kCloseUpImage;
    }
    requests.push_back(r);
  }
  std::stable_sort(
      requests.begin(), requests.end(),
      [](const ObservationRequest& a, const ObservationRequest& b) { return a.value > b.value; });
  if (requests.size() > static_cast<std::size_t>(options_.max_requests)) {
    requests.resize(static_cast<std::size_t>(options_.max_requests));
  }
  return requests;
}

std::vector<ObservationRequest> SelectSites(const std::vector<GroundMatch>& matches,
                                            const SignatureSet& signatures, const Ellipsoid& body,
                                            const SiteSelectionOptions& options) {
  SiteSelector selector(signatures, body, options);
  for (const GroundMatch& m : matches) selector.Add(m);
  return selector.Select();
}

}  // namespace aeroasis
