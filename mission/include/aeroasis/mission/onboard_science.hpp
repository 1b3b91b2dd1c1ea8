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
#include <string_view>
#include <vector>

#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/prioritization.hpp"
#include "aeroasis/analysis/site_selection.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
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
  // Why the store refused the frame's products (a full store); the analysis still counts.
  std::optional<std::string> store_refused;
};

// The onboard science's own tunables, and those of the analysis it runs. Ranges, units and
// descriptions: Parameters() (onboard_science.cpp).
struct OnboardScienceOptions {
  double same_site_m = 600;
  double repeated_unit_factor = 0.6;
  int jpeg_quality = 90;
  AnalyzerOptions analysis;
  PrioritizationOptions prioritization;
  SiteSelectionOptions site_selection = OnboardSiteSelectionOptions();

  static const ParameterTable<OnboardScienceOptions>& Parameters();
  Status Validate(std::string_view source = "science") const;
  // This struct's values, then each nested struct's on its own line.
  std::string Describe() const;
};

// A downlink pass as the mission makes it.
struct SciencePass {
  DownlinkPass pass;
  // Why the pass's summary product could not be stored (a full store): the pass went on over
  // what the store holds, without it.
  std::optional<std::string> summary_refused;
};

class OnboardScience {
 public:
  // `signatures`: an embedded signature set name or a file; `store_dir` empty: products are
  // valued but not stored (campaign runs); `store_capacity_bytes`: what the store may hold.
  static Result<std::unique_ptr<OnboardScience>> Create(
      const std::string& signatures, const LocalFrame& frame, const std::string& store_dir,
      std::optional<std::uint64_t> store_capacity_bytes = std::nullopt,
      const OnboardScienceOptions& options = {});

  // Analyses one science frame taken at mission time t. A store that refuses the frame's
  // products (full) is said in store_refused, not an error: the analysis and its site requests
  // still count. Errors: the frame cannot be analysed or encoded, the store fails otherwise.
  Result<ScienceFrameResult> ProcessFrame(const CapturedImage& image, MissionTime t);

  // Stores a sonde's descent as a product in the summary band: a few kilobytes of in-situ data
  // that no image gives, worth sending early. Returns its product id.
  Result<std::string> StoreSonde(const std::string& observation_id, const SondeDescent& sonde,
                                 double site_value);

  // A downlink pass with `budget_bytes`: stores the current summary, plans the pass, and -- the
  // simulated ground receiving everything -- acknowledges it. A summary the store refuses does
  // not stop the pass (SciencePass::summary_refused). Nullopt without a store.
  Result<std::optional<SciencePass>> Downlink(MissionTime t, std::uint64_t budget_bytes);

  // Storage full (fault injection): the store's capacity becomes what it holds now, so it
  // refuses every new product. Returns the bytes held; nullopt without a store.
  Result<std::optional<std::uint64_t>> FillStore();

  const SignatureSet& signatures() const { return *signatures_; }
  int frames() const { return frames_; }

 private:
  OnboardScience() = default;
  bool AlreadyRequested(const ObservationRequest& request) const;
  // Whether a Put of `bytes` that failed was refused for the capacity (store full).
  bool Refused(std::uint64_t bytes) const;

  std::unique_ptr<SignatureSet> signatures_;  // the analyzer's and prioritizer's, by reference
  std::optional<ImageAnalyzer> analyzer_;
  std::optional<Prioritizer> prioritizer_;
  std::optional<SummaryBuilder> summary_;
  std::optional<ProductStore> store_;
  OnboardScienceOptions options_;
  LocalFrame frame_{GeoPoint{}};
  std::optional<SiteSelector> sites_;  // every match located so far
  std::vector<ObservationRequest> requested_;
  int frames_ = 0;
  int summaries_ = 0;
  int sondes_ = 0;
};

}  // namespace aeroasis
