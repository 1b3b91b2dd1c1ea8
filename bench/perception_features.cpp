// The onboard science's feature extraction on a real colour frame of each aerial flight: the
// frame segmented, every region and the whole frame featurised, on one core (OpenCV held to one
// thread). Target: under a second a frame. Prints each frame's best thread-CPU time of three
// (after one run that warms the extractor's buffers) beside the target, with PASS/FAIL.
//
// Usage: perception_features [--data DIR]
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "aeroasis/core/statistics.hpp"
#include "aeroasis/perception/feature_extraction.hpp"
#include "aeroasis/vehicle/image_io.hpp"

namespace {

constexpr double kTargetMs = 1000.0;

struct Case {
  const char* flight;
  const char* frame;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace aeroasis;
  std::string data = AEROASIS_SHARED_DATA_DIR "/aerial";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--data" && i + 1 < argc) {
      data = argv[++i];
    } else {
      std::fprintf(stderr, "usage: perception_features [--data DIR]\n");
      return 2;
    }
  }
  cv::setNumThreads(1);
  auto extractor = FeatureExtractor::Create();
  if (!extractor) {
    std::fprintf(stderr, "%s\n", extractor.error().message.c_str());
    return 1;
  }
  const Case cases[] = {{"seneca_a", "IMG_0474.jpg"},
                        {"brighton_beach", "DJI_0018.jpg"},
                        {"caliterra", "IMG_9354.jpg"}};
  bool all_pass = true;
  std::printf("%-16s %-14s %10s %8s %12s %10s %s\n", "flight", "frame", "size", "regions",
              "best ms CPU", "target", "result");
  for (const Case& c : cases) {
    const std::string frame = c.frame;
    const std::string path = data + "/" + c.flight + "/" + frame;
    auto image = ReadImageFile(path);
    if (!image) {
      std::printf("%-16s %s\n", c.flight, image.error().message.c_str());
      all_pass = false;
      continue;
    }
    if (!extractor->Extract(*image, nullptr, nullptr)) {  // warms the buffers
      std::printf("%-16s %s: extraction failed\n", c.flight, frame.c_str());
      all_pass = false;
      continue;
    }
    std::vector<double> ms;
    std::size_t regions = 0;
    for (int run = 0; run < 3; ++run) {
      const double start = ThreadCpuMs();
      auto r = extractor->Extract(*image, nullptr, nullptr);
      ms.push_back(ThreadCpuMs() - start);
      if (r) regions = r->regions.size();
    }
    const double best = *std::min_element(ms.begin(), ms.end());
    const bool pass = best < kTargetMs && regions > 0;
    all_pass = all_pass && pass;
    std::printf("%-16s %-14s %10s %8zu %12.1f %10s %s\n", c.flight, frame.c_str(),
                fmt::format("{}x{}", image->width, image->height).c_str(), regions, best,
                fmt::format("< {:.0f}", kTargetMs).c_str(), pass ? "PASS" : "FAIL");
  }
  return all_pass ? 0 : 1;
}
