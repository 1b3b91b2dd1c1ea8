#pragma once
// The science half of the onboard stack, as the mission wires it: each science-camera frame is
// analysed (signatures, novelty, bad data), valued against what is already queued, and stored as
// data products (full image, reduced image, thumbnail) in the persistent store; the located
// matches accumulate, and site selection turns their clusters into opportunistic observation
// requests. Downlink passes drain the store's queue by value, summaries first.
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/prioritization.hpp"
#include "aeroasis/analysis/site_selection.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/data/downlink.hpp"
#include "aeroasis/data/product_store.hpp"
#include "aeroasis/vehicle/image.hpp"
#include "aeroasis/vehicle/vehicle.hpp"

namespace aeroasis {

struct ScienceFrameResult {
  std::string product_id;
  bool bad_data = false;
  std::string best_signature;  // empty: no science signature matched
  double match_score = 0;
  double novelty = 0;
  double value = 0;
  int products_stored = 0;
  // Located regions per best signature (science signatures, not bad data): what the frame saw.
  std::map<std::string, int> located_regions;
  std::vector<ObservationRequest> new_requests;  // sites not requested before
};

class OnboardScience {
 public:
  // `signatures`: an embedded signature set name or a file; `store_dir` empty: products are
  // valued but not stored (campaign runs).
  static Result<std::unique_ptr<OnboardScience>> Create(const std::string& signatures,
                                                        const LocalFrame& frame,
                                                        const std::string& store_dir);

  // Analyses one science frame taken at mission time t. Errors: the store refused a product (the
  // frame's analysis still counts for site selection).
  Result<ScienceFrameResult> ProcessFrame(const CapturedImage& image, MissionTime t);

  // Stores a sonde's descent as a product in the summary band: a few kilobytes of in-situ data
  // that no image gives, worth sending early. Returns its product id.
  Result<std::string> StoreSonde(const std::string& observation_id, const SondeDescent& sonde,
                                 double site_value);

  // A downlink pass with `budget_bytes`: stores the current summary, plans the pass, and -- the
  // simulated ground receiving everything -- acknowledges it. Nullopt without a store.
  Result<std::optional<DownlinkPass>> Downlink(MissionTime t, std::uint64_t budget_bytes);

  const SignatureSet& signatures() const { return *signatures_; }
  int frames() const { return frames_; }

 private:
  OnboardScience() = default;
  bool AlreadyRequested(const ObservationRequest& request) const;

  std::unique_ptr<SignatureSet> signatures_;  // the analyzer's and prioritizer's, by reference
  std::optional<ImageAnalyzer> analyzer_;
  std::optional<Prioritizer> prioritizer_;
  std::optional<SummaryBuilder> summary_;
  std::optional<ProductStore> store_;
  LocalFrame frame_{GeoPoint{}};
  std::vector<GroundMatch> matches_;
  std::vector<ObservationRequest> requested_;
  int frames_ = 0;
  int summaries_ = 0;
  int sondes_ = 0;
};

}  // namespace aeroasis
