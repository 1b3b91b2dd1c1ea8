// The onboard science's feature extraction on a real colour frame of each aerial flight: the
// frame segmented, every region and the whole frame featurised, on one core (OpenCV held to one
// thread). Target: under a second a frame. Prints each frame's best thread-CPU time of three
// (after one run that warms the extractor's buffers) beside the target, with PASS/FAIL, and a
// digest of everything the extraction returned (labels, region geometry, every feature value's
// bits), so two builds' outputs can be compared for identity.
//
// Usage: perception_features [--data DIR] [--frame PATH]...
//   --frame adds a frame of any size (e.g. a simulated science frame from sim_render --dump).
#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "aeroasis/core/statistics.hpp"
#include "aeroasis/perception/feature_extraction.hpp"
#include "aeroasis/vehicle/image_io.hpp"

namespace {

constexpr double kTargetMs = 1000.0;

struct Case {
  std::string flight;
  std::string frame;
  std::string path;
};

// FNV-1a over the bytes of each value, chained.
class Digest {
 public:
  template <class T>
  void Add(const T& value) {
    unsigned char bytes[sizeof(T)];
    std::memcpy(bytes, &value, sizeof(T));
    for (const unsigned char b : bytes) {
      h_ ^= b;
      h_ *= 0x100000001b3ULL;
    }
  }
  template <class T>
  void AddAll(const std::vector<T>& values) {
    Add(values.size());
    for (const T& v : values) Add(v);
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

std::uint64_t DigestOf(const aeroasis::FeatureExtractionResult& r) {
  Digest d;
  d.Add(r.channels);
  d.AddAll(r.image_features);
  d.Add(r.labels.width);
  d.Add(r.labels.height);
  d.AddAll(r.labels.labels);
  d.Add(r.regions.size());
  for (const aeroasis::RegionFeatures& g : r.regions) {
    d.Add(g.id);
    d.Add(g.area_px);
    d.Add(g.centroid_px.x());
    d.Add(g.centroid_px.y());
    for (const int b : {g.bbox_x0, g.bbox_y0, g.bbox_x1, g.bbox_y1}) d.Add(b);
    d.AddAll(g.neighbours);
    d.AddAll(g.values);
  }
  return d.value();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace aeroasis;
  std::string data = AEROASIS_SHARED_DATA_DIR "/aerial";
  std::vector<std::string> extra;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--data" && i + 1 < argc) {
      data = argv[++i];
    } else if (a == "--frame" && i + 1 < argc) {
      extra.push_back(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: perception_features [--data DIR] [--frame PATH]...\n");
      return 2;
    }
  }
  cv::setNumThreads(1);
  auto extractor = FeatureExtractor::Create();
  if (!extractor) {
    std::fprintf(stderr, "%s\n", extractor.error().message.c_str());
    return 1;
  }
  std::vector<Case> cases;
  const std::pair<const char*, const char*> flights[] = {{"seneca_a", "IMG_0474.jpg"},
                                                         {"brighton_beach", "DJI_0018.jpg"},
                                                         {"caliterra", "IMG_9354.jpg"}};
  for (const auto& [flight, frame] : flights) {
    cases.push_back({flight, frame, data + "/" + flight + "/" + frame});
  }
  for (const std::string& path : extra) {
    cases.push_back({"(--frame)", path.substr(path.find_last_of('/') + 1), path});
  }
  bool all_pass = true;
  std::printf("%-16s %-16s %10s %8s %12s %10s %-6s %s\n", "flight", "frame", "size", "regions",
              "best ms CPU", "target", "result", "digest");
  for (const Case& c : cases) {
    const std::string& frame = c.frame;
    auto image = ReadImageFile(c.path);
    if (!image) {
      std::printf("%-16s %s\n", c.flight.c_str(), image.error().message.c_str());
      all_pass = false;
      continue;
    }
    if (!extractor->Extract(*image, nullptr, nullptr)) {  // warms the buffers
      std::printf("%-16s %s: extraction failed\n", c.flight.c_str(), frame.c_str());
      all_pass = false;
      continue;
    }
    std::vector<double> ms;
    std::size_t regions = 0;
    std::uint64_t digest = 0;
    for (int run = 0; run < 3; ++run) {
      const double start = ThreadCpuMs();
      auto r = extractor->Extract(*image, nullptr, nullptr);
      ms.push_back(ThreadCpuMs() - start);
      if (r) {
        regions = r->regions.size();
        digest = DigestOf(*r);
      }
    }
    const double best = *std::min_element(ms.begin(), ms.end());
    const bool pass = best < kTargetMs && regions > 0;
    all_pass = all_pass && pass;
    std::printf("%-16s %-16s %10s %8zu %12.1f %10s %-6s %016llx\n", c.flight.c_str(), frame.c_str(),
                fmt::format("{}x{}", image->width, image->height).c_str(), regions, best,
                fmt::format("< {:.0f}", kTargetMs).c_str(), pass ? "PASS" : "FAIL",
                static_cast<unsigned long long>(digest));
  }
  return all_pass ? 0 : 1;
}
