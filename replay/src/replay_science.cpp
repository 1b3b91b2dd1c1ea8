#include "replay_science.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <optional>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_text.hpp"

namespace aeroasis {
namespace {

class ScienceObserver final : public ReplayObserver {
 public:
  ScienceObserver(const LocalFrame& frame, std::string signatures, double interval_s,
                  std::unique_ptr<ReplayScience> science)
      : frame_(frame),
        signatures_(std::move(signatures)),
        interval_s_(interval_s),
        science_(std::move(science)) {}

  std::string name() const override { return "science"; }

  void OnFrame(const CapturedImage& image, const FrameReport& report) override {
    // The science cadence: overlapping survey frames a few seconds apart see the same ground.
    if (last_analysed_s_ && report.t < *last_analysed_s_ + interval_s_) return;
    last_analysed_s_ = report.t;
    // What the aerobot knew: its own estimate of where it was, and the height it scaled by.
    CapturedImage seen = image;
    seen.metadata.gps_position = report.solution.position;
    if (report.height_agl_m > 0) seen.metadata.height_agl_m = report.height_agl_m;
    auto analysed = science_->Analyse(seen, report.t);
    ++frames_;
    if (!analysed) {
      faults_.push_back(fmt::format("{}: {}", image.metadata.frame_name, analysed.error().message));
      spdlog::warn("science: {}", faults_.back());
      return;
    }
    products_ += analysed->products_stored;
    bad_data_ += analysed->bad_data ? 1 : 0;
    for (ObservationRequest& r : analysed->new_requests) {
      spdlog::info("science: {} raised a {} target ({}, value {:.2f}, {} matches)",
                   image.metadata.frame_name, SiteRequestKindName(r.kind), r.signature, r.value,
                   r.support);
      targets_.push_back({report.t, image.metadata.frame_name, std::move(r)});
    }
  }

  Status Finish(const std::vector<TrajectoryPoint>& /*trajectory*/,
                const std::filesystem::path& out_dir, nlohmann::json& summary) override {
    nlohmann::json features = nlohmann::json::array();
    for (std::size_t i = 0; i < targets_.size(); ++i) {
      const Target& t = targets_[i];
      features.push_back(
          {{"type", "Feature"},
           {"geometry",
            {{"type", "Point"},
             {"coordinates", {t.request.location.lon_deg, t.request.location.lat_deg}}}},
           {"properties",
            {{"id", fmt::format("target-{}", i + 1)},
             {"kind", SiteRequestKindName(t.request.kind)},
             {"signature", t.request.signature},
             {"value", t.request.value},
             {"support", t.request.support},
             {"extent_m", t.request.extent_m},
             {"raised_at_s", t.t},
             {"raised_by_frame", t.frame_name}}}});
    }
    const nlohmann::json geojson = {{"type", "FeatureCollection"}, {"features", features}};
    const std::string path = (out_dir / "targets.geojson").string();
    if (auto w = WriteFileAtomically(path, JsonText(geojson, 2) + "\n"); !w) return w;
    summary["science"] = {{"signatures", signatures_},
                          {"interval_s", interval_s_},
                          {"frames_analysed", frames_},
                          {"products_stored", products_},
                          {"bad_data_frames", bad_data_},
                          {"targets", targets_.size()},
                          {"faults", faults_}};
    spdlog::info("science: {} frames analysed, {} products in {}, {} targets in {}", frames_,
                 products_, (out_dir / "store").string(), targets_.size(), path);
    return {};
  }

  void AddToReport(MapFigure& map, HtmlReport& /*report*/) const override {
    for (std::size_t i = 0; i < targets_.size(); ++i) {
      const Target& t = targets_[i];
      const Eigen::Vector3d enu = frame_.ToEnu(t.request.location);
      MapMarker m;
      m.position = {enu.x(), enu.y()};
      m.label = fmt::format("target-{}", i + 1);
      m.tooltip = fmt::format("target-{}: {} ({}), value {:.2f}, raised by {}", i + 1,
                              SiteRequestKindName(t.request.kind), t.request.signature,
                              t.request.value, t.frame_name);
      m.legend = "onboard target";
      m.tolerance_m = t.request.extent_m;
      map.markers.push_back(std::move(m));
    }
  }

 private:
  struct Target {
    MissionTime t = 0;
    std::string frame_name;
    ObservationRequest request;
  };
  LocalFrame frame_;
  std::string signatures_;
  double interval_s_;
  std::unique_ptr<ReplayScience> science_;
  std::optional<MissionTime> last_analysed_s_;
  int frames_ = 0;
  int products_ = 0;
  int bad_data_ = 0;
  std::vector<Target> targets_;
  std::vector<std::string> faults_;
};

}  // namespace

std::unique_ptr<ReplayObserver> MakeScienceObserver(const LocalFrame& frame,
                                                    const std::string& signatures,
                                                    double interval_s,
                                                    std::unique_ptr<ReplayScience> science) {
  return std::make_unique<ScienceObserver>(frame, signatures, interval_s, std::move(science));
}

}  // namespace aeroasis
