#pragma once
// Site selection: clusters of high-value signature matches on the ground become observation
// requests for the planner. Analysis does not depend on planning; apps/ turns each
// ObservationRequest into a planner goal.
#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

enum class SiteRequestKind {
  kCloseUpImage,       // one compact site: image it from closer
  kLowAltitudeSurvey,  // a spread-out unit: fly a low pass over it
  kSondeDrop,          // a compact site of the highest value: drop a sonde on it
};
const char* SiteRequestKindName(SiteRequestKind kind);

// One located match (a region's or an image's) fed to site selection.
struct GroundMatch {
  GeoPoint location;
  double area_m2 = 0;
  int signature = -1;  // index in the SignatureSet
  double score = 0;    // match score [0, 1]
};

struct ObservationRequest {
  GeoPoint location;  // area-weighted centroid of the cluster
  double value = 0;   // [0, 1]
  SiteRequestKind kind = SiteRequestKind::kCloseUpImage;
  std::string signature;  // the signature that raised it
  int support = 0;        // matches in the cluster
  double extent_m = 0;    // largest distance of a member from the centroid
  double area_m2 = 0;     // summed area of the members
};

struct SiteSelectionOptions {
  double min_match_score = 0.6;  // weaker matches are ignored
  double min_value = 0.3;        // match value = score * science_value; weaker ones ignored
  // Matches whose regions come this close (single linkage; centroid distance less both regions'
  // equivalent radii) form one cluster.
  double cluster_radius_m = 150;
  int min_support = 1;  // clusters with fewer matches are dropped
  // A cluster spreading wider than this asks for a low-altitude survey instead of a close-up.
  double survey_min_extent_m = 250;
  // A compact cluster at least this valuable asks for a sonde drop.
  double sonde_min_value = 0.9;
  int max_requests = 20;  // best first
  static const ParameterTable<SiteSelectionOptions>& Parameters();
  Status Validate(std::string_view source = "site_selection") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// The settings onboard flight uses (`aeroasis fly`, and the signature tool's transect check): an
// onboard request costs the plan time and energy, so only strong, well-supported evidence raises
// one.
SiteSelectionOptions OnboardSiteSelectionOptions();

// The matches of a scene worth considering: its regions that are not bad data, located, whose best
// signature is not an artefact.
std::vector<GroundMatch> GroundMatches(const SceneAnalysis& scene);

// Clusters matches per signature and returns requests, highest value first. `body` is the surface
// the matches lie on: cluster radii and extents are metres on it. A cluster's value
// combines its members as independent evidence, 1 - prod(1 - score_i * science_value), so more
// matching ground raises it, never above 1.
std::vector<ObservationRequest> SelectSites(const std::vector<GroundMatch>& matches,
                                            const SignatureSet& signatures, const Ellipsoid& body,
                                            const SiteSelectionOptions& options = {});

// SelectSites over a growing set of matches (a mission's, frame by frame): each match is linked
// to the earlier ones once, when added, so selecting after every frame costs the new pairs and
// not all of them again. Select() gives what SelectSites gives for the matches added so far.
// `signatures` must outlive it.
class SiteSelector {
 public:
  SiteSelector(const SignatureSet& signatures, const Ellipsoid& body,
               SiteSelectionOptions options = {});
  void Add(const GroundMatch& match);
  std::vector<ObservationRequest> Select() const;

 private:
  std::size_t Root(std::size_t candidate) const;  // of its cluster (union-find)

  const SignatureSet& signatures_;
  Ellipsoid body_;
  SiteSelectionOptions options_;
  std::vector<GroundMatch> candidates_;      // the matches strong enough to count
  std::vector<Eigen::Vector3d> on_surface_;  // their surface points, body-centred Cartesian m
  mutable std::vector<std::size_t> parent_;  // union-find; paths are halved as they are walked
};

}  // namespace aeroasis
