// The science frame's superpixels (perception/src/superpixels.hpp): every kernel this CPU runs
// gives OpenCV contrib's ximgproc SLIC labels, pixel for pixel -- on real aerial frames and
// simulated science frames, prepared as the segmenter prepares them (shrunk, in Lab), in grey,
// at sizes the seeding grid does not divide, over a range of superpixel sizes, compactness and
// iterations, with and without the connectivity pass, and with superpixels so large that the
// centres' sums leave float's whole numbers.
#include "superpixels.hpp"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/slic.hpp>
#include <string>
#include <vector>

#include "aeroasis/sim/camera.hpp"
#include "aeroasis/sim/terrain.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "common/pose_at.hpp"
#include "common/shared_data.hpp"

namespace aeroasis::feature_detail {
namespace {

struct Settings {
  int region_size;
  float ruler;
  int iterations;
  int min_element_percent;
};

cv::Mat OpenCvLabels(const cv::Mat& image, const Settings& s) {
  const cv::Ptr<cv::ximgproc::SuperpixelSLIC> slic =
      cv::ximgproc::createSuperpixelSLIC(image, cv::ximgproc::SLIC, s.region_size, s.ruler);
  slic->iterate(s.iterations);
  slic->enforceLabelConnectivity(s.min_element_percent);
  cv::Mat labels;
  slic->getLabels(labels);
  return labels;
}

// The number of pixels whose labels differ.
int Differences(const cv::Mat& a, const cv::Mat& b) {
  EXPECT_EQ(a.size(), b.size());
  EXPECT_EQ(a.type(), CV_32S);
  EXPECT_EQ(b.type(), CV_32S);
  if (a.size() != b.size() || a.type() != b.type()) return -1;
  return cv::countNonZero(a != b);
}

void ExpectOpenCvLabels(const cv::Mat& image, const Settings& s, const std::string& what) {
  const cv::Mat expected = OpenCvLabels(image, s);
  double max_label = 0;
  cv::minMaxLoc(expected, nullptr, &max_label);
  EXPECT_GT(max_label, 0) << what << ": more than one superpixel";
  SlicSuperpixels slic;
  for (const SlicKernel kernel : AvailableSlicKernels()) {
    cv::Mat got;
    slic.Run(image, s.region_size, s.ruler, s.iterations, s.min_element_percent, &got, kernel);
    EXPECT_EQ(Differences(expected, got), 0)
        << what << ", kernel " << static_cast<int>(kernel) << ", region " << s.region_size
        << ", ruler " << s.ruler << ", iterations " << s.iterations << ", min element "
        << s.min_element_percent;
  }
}

// As the segmenter prepares a frame: shrunk by halves to at most 512 px a side, in Lab.
cv::Mat Prepared(const cv::Mat& bgr) {
  cv::Mat work = bgr;
  while (std::max(work.cols, work.rows) > 512) {
    cv::Mat half;
    cv::resize(work, half, {(work.cols + 1) / 2, (work.rows + 1) / 2}, 0, 0, cv::INTER_AREA);
    work = half;
  }
  cv::Mat lab;
  cv::cvtColor(work, lab, cv::COLOR_BGR2Lab);
  return lab;
}

cv::Mat AsMat(const Image& image) {
  return cv::Mat(image.height, image.width, image.channels == 3 ? CV_8UC3 : CV_8UC1,
                 const_cast<std::uint8_t*>(image.pixels.data()))
      .clone();
}

std::vector<cv::Mat> RealFrames() {
  const char* frames[] = {"seneca_a/IMG_0474.jpg",       "seneca_a/IMG_0480.jpg",
                          "brighton_beach/DJI_0018.jpg", "brighton_beach/DJI_0027.jpg",
                          "caliterra/IMG_9354.jpg",      "caliterra/IMG_9366.jpg"};
  std::vector<cv::Mat> out;
  for (const char* f : frames) {
    auto image = ReadImageFile(testing::SharedDataPath(std::string("aerial/") + f));
    EXPECT_TRUE(image.has_value()) << f;
    if (image) out.push_back(AsMat(*image));
  }
  return out;
}

TEST(SlicSuperpixels, EveryKernelGivesOpenCvsLabelsOnRealFrames) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  cv::setNumThreads(1);
  const std::vector<cv::Mat> frames = RealFrames();
  ASSERT_EQ(frames.size(), 6U);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const cv::Mat lab = Prepared(frames[i]);
    const std::string what = "real frame " + std::to_string(i);
    // The segmenter's defaults, then other sizes, compactness and iteration counts.
    ExpectOpenCvLabels(lab, {12, 10.0f, 4, 25}, what);
    if (i % 2 == 0) {
      ExpectOpenCvLabels(lab, {7, 25.0f, 10, 25}, what);
      ExpectOpenCvLabels(lab, {20, 3.5f, 2, 0}, what);
      cv::Mat grey;
      cv::cvtColor(frames[i], grey, cv::COLOR_BGR2GRAY);
      cv::resize(grey, grey, {333, 251}, 0, 0, cv::INTER_AREA);
      ExpectOpenCvLabels(grey, {12, 10.0f, 4, 25}, what + " in grey, 333x251");
      ExpectOpenCvLabels(grey, {9, 0.5f, 3, 60}, what + " in grey, 333x251");
    }
  }
}

TEST(SlicSuperpixels, GivesOpenCvsLabelsWhereTheCentresSumsRound) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/caliterra");
  cv::setNumThreads(1);
  auto image = ReadImageFile(testing::SharedDataPath("aerial/caliterra/IMG_9354.jpg"));
  ASSERT_TRUE(image.has_value());
  // Full size with 200-px superpixels: a cell's sum of column numbers passes 2^24.
  ExpectOpenCvLabels(AsMat(*image), {200, 10.0f, 3, 25}, "a full-size frame");
}

TEST(SlicSuperpixels, EveryKernelGivesOpenCvsLabelsOnSimulatedScienceFrames) {
  cv::setNumThreads(1);
  TerrainSpec spec;
  spec.style = "titan";
  spec.seed = 5;
  spec.extent_m = 2000;
  spec.resolution_m = 2;
  const LocalFrame frame(GeoPoint{-10.0, 140.0, 0.0}, Ellipsoid::Titan());
  auto terrain = MakeTerrain(spec, frame, "superpixels_test");
  ASSERT_TRUE(terrain.has_value()) << terrain.error().message;
  const CameraModel camera = CameraModel::DownLooking(CameraSpec{1024, 768, 60.0, 3, 2.0});
  int view = 0;
  for (const Pose& pose :
       {testing::PoseAt({200, 400, 600}, 30, 2, 1), testing::PoseAt({-300, 100, 400}, 120, -4, 3),
        testing::PoseAt({0, -500, 800}, 250, 1, -2)}) {
    Rng rng(11 + view);
    const Image image = RenderView(*terrain, camera, pose, &rng);
    const cv::Mat lab = Prepared(AsMat(image));
    ExpectOpenCvLabels(lab, {12, 10.0f, 4, 25}, "simulated view " + std::to_string(view));
    ExpectOpenCvLabels(lab, {16, 40.0f, 6, 25}, "simulated view " + std::to_string(view));
    ++view;
  }
}

}  // namespace
}  // namespace aeroasis::feature_detail
