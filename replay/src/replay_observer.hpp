#pragma once
// A product of a replay built from the frames as they go by (the mosaic, the terrain, the
// science): ReplayFlight (replay.cpp) makes them and calls each frame by frame, then once at the
// end.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/visual_navigator.hpp"
#include "aeroasis/report/html_report.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

// Watches the replay frame by frame and writes its products at the end.
class ReplayObserver {
 public:
  virtual ~ReplayObserver() = default;
  virtual std::string name() const = 0;
  virtual void OnFrame(const CapturedImage& image, const FrameReport& report) = 0;
  // Called once after the last frame with the final (smoothed) trajectory; may add its own
  // figures to the summary.
  virtual Status Finish(const std::vector<TrajectoryPoint>& trajectory,
                        const std::filesystem::path& out_dir, nlohmann::json& summary) = 0;
  // Called after Finish(), to add the product to report.html: e.g. the mosaic under the tracks
  // (map.background = MapBackground{png bytes, its ENU extent}; EncodeRaster shrinks a large one)
  // and/or sections of its own (report.AddSection("mosaic", "Mosaic")...), which follow the
  // error plot. The map is drawn after every observer has run.
  virtual void AddToReport(MapFigure& /*map*/, HtmlReport& /*report*/) const {}
};

}  // namespace aeroasis
