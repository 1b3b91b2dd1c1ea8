#pragma once
// Internal to feature extraction: SLIC superpixels (Achanta et al., "SLIC Superpixels Compared
// to State-of-the-art Superpixel Methods", TPAMI 2012) computed as OpenCV contrib's ximgproc does
// with its SLIC algorithm, seeds perturbed to the lowest gradient of their 3x3 neighbourhood,
// and its connectivity pass -- the same labels, pixel for pixel. Every float operation of the
// assignment step is ximgproc's, in its order (this file is built without fused multiply-adds),
// and the nearest seed wins ties by the lower index, as ximgproc's seed-by-seed sweep does.
// What differs is the layout: planar float channels read row by row in vector lanes, the
// centres' sums taken in integers (exact, so equal to ximgproc's float sums while those stay
// below 2^24; beyond, its column-major float sums are replayed), and no per-seed task dispatch.
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace aeroasis::feature_detail {

// The assignment step's kernels: kPortable is the baseline x86-64 build, the others the
// instruction sets this CPU may have; every one gives the same labels.
enum class SlicKernel { kPortable, kAvx2, kAvx512 };

// The kernels this CPU can run, the fastest first (kPortable always, last).
std::vector<SlicKernel> AvailableSlicKernels();

class SlicSuperpixels {
 public:
  // `image` is CV_8UC1 or CV_8UC3; writes CV_32S labels of its size. `region_size` is the
  // seeding grid's side in pixels, `ruler` the compactness; `min_element_percent` (0..100) is
  // the connectivity pass's fragment threshold as a percentage of the mean superpixel area (0:
  // no connectivity pass).
  void Run(const cv::Mat& image, int region_size, float ruler, int iterations,
           int min_element_percent, cv::Mat* labels, SlicKernel kernel);
  void Run(const cv::Mat& image, int region_size, float ruler, int iterations,
           int min_element_percent, cv::Mat* labels) {
    Run(image, region_size, ruler, iterations, min_element_percent, labels,
        AvailableSlicKernels().front());
  }

 private:
  void SeedGrid(int region_size);
  void PerturbSeeds();
  void UpdateCentres();
  void EnforceConnectivity(int min_element_percent, std::int32_t* out);

  int width_ = 0, height_ = 0, channels_ = 0;
  std::vector<float> planes_[3];      // the image's channels as floats, row-major
  std::vector<std::uint8_t> pixels_;  // interleaved, as given
  // Seeds: colour per channel, position.
  std::vector<float> seed_colour_[3], seed_x_, seed_y_;
  std::vector<float> distance_;
  std::vector<std::int32_t> labels_;
  std::vector<std::int64_t> sum_[3], sum_x_, sum_y_;
  std::vector<int> count_;
  std::vector<int> queue_;
};

}  // namespace aeroasis::feature_detail
