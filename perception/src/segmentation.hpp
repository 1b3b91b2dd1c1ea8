#pragma once
// Internal to feature extraction: segmentation of a frame into regions that follow terrain
// units. SLIC superpixels (superpixels.hpp: the labels of OpenCV contrib's ximgproc) give
// boundaries that hug the image edges; a region adjacency graph then merges neighbours whose
// appearance is alike -- first by their surroundings (texture context), then by their own pixels
// -- and absorbs regions below a minimum size.
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "aeroasis/perception/feature_extraction.hpp"
#include "superpixels.hpp"

namespace aeroasis::feature_detail {

class Segmenter {
 public:
  // `image` is CV_8UC1 or CV_8UC3 (BGR); `nodata` is CV_8U (255 = fill) of the same size, or
  // empty when the frame has none. Writes CV_32S labels of the image's size with ids
  // 0..count-1 numbered in raster order of first appearance, and returns count.
  int Run(const cv::Mat& image, const cv::Mat& nodata, const FeatureExtractionOptions& options,
          cv::Mat* labels);

 private:
  // Descriptor maps, each summarised per node as a pixel-weighted mixture of its superpixels'
  // robust statistics (median, MAD). "Fine" descriptors describe a cell's own pixels: the
  // intensity channels (grey or Lab) and the log fine-texture energy. "Coarse" ones describe
  // its surroundings over about a superpixel: smoothed intensity, local RMS contrast and
  // smoothed fine texture; they are what ties the crest and trough cells of a dune field
  // together, and what tells a dune trough from a plain of the same brightness.
  static constexpr int kMaxDims = 7;
  enum class Scale { kFine, kCoarse, kEither };
  struct Node {
    double n = 0;  // pixels of the segmentation image
    // Sums over superpixels of n * median and n * (robust sd^2 + median^2), per descriptor.
    double sum[kMaxDims] = {}, sum_sq[kMaxDims] = {};
    double nodata = 0;
    std::vector<int> neighbours;  // alive neighbours, ascending
    int version = 0;
    bool alive = true;
  };
  double Distance(const Node& a, const Node& b, Scale scale) const;
  int Find(int i);
  int Merge(int a, int b);
  // Merges the most similar adjacent pair at `scale` while its distance is below `threshold`
  // and more than `keep_at_least` nodes are alive.
  void MergeBelow(double threshold, Scale scale, int keep_at_least);
  // Merges every node smaller than min_px into its most similar neighbour, smallest first.
  void AbsorbSmall(double min_px);

  int intensity_channels_ = 1;
  int dims_ = 0;  // intensity_channels_ + 4
  double floor_sq_[kMaxDims] = {};
  int alive_ = 0;
  SlicSuperpixels slic_;
  std::vector<Node> nodes_;
  std::vector<int> parent_;
  std::vector<int> pixel_order_, cell_start_;
  std::vector<float> values_, select_work_, select_scratch_;
  cv::Mat work_, work_grey_, slic_input_, nodata_work_, sp_labels_;
  cv::Mat grey_f_, blur_, fine_texture_, smooth_, contrast_, smooth_texture_, scratch_;
};

}  // namespace aeroasis::feature_detail
