// The interior depths' distance transform (perception/src/chamfer_distance.hpp) gives
// cv::distanceTransform's DIST_L2 3x3 values bit for bit: on the boundaries of superpixels of
// real frames, on random masks from sparse to dense, with no zero pixel or a single one, and on
// images of one row or one column.
#include "chamfer_distance.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "aeroasis/vehicle/image_io.hpp"
#include "common/shared_data.hpp"
#include "superpixels.hpp"

namespace aeroasis::feature_detail {
namespace {

void ExpectOpenCvDistances(const cv::Mat& zeros, const std::string& what) {
  cv::Mat expected, got;
  cv::distanceTransform(zeros, expected, cv::DIST_L2, 3, CV_32F);
  ChamferDistance(zeros, &got);
  ASSERT_EQ(got.type(), CV_32F) << what;
  ASSERT_EQ(got.size(), expected.size()) << what;
  int differing = 0;
  for (int y = 0; y < zeros.rows; ++y) {
    // Bits, not values: the same float in every pixel.
    differing += std::memcmp(got.ptr(y), expected.ptr(y), sizeof(float) * zeros.cols) != 0;
  }
  EXPECT_EQ(differing, 0) << what << ": rows that differ";
}

cv::Mat RandomMask(int width, int height, double zero_share, std::mt19937* rng) {
  std::bernoulli_distribution zero(zero_share);
  cv::Mat mask(height, width, CV_8U);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) mask.at<std::uint8_t>(y, x) = zero(*rng) ? 0 : 255;
  }
  return mask;
}

TEST(ChamferDistance, GivesOpenCvsDistancesOnRandomMasks) {
  std::mt19937 rng(20261225);
  for (const double share : {0.5, 0.05, 0.002, 0.00002}) {
    ExpectOpenCvDistances(RandomMask(331, 247, share, &rng),
                          "random mask, zero share " + std::to_string(share));
  }
  ExpectOpenCvDistances(RandomMask(1, 300, 0.01, &rng), "one column");
  ExpectOpenCvDistances(RandomMask(300, 1, 0.01, &rng), "one row");
  cv::Mat none(120, 90, CV_8U, cv::Scalar(255));
  ExpectOpenCvDistances(none, "no zero pixel");
  cv::Mat one = none.clone();
  one.at<std::uint8_t>(119, 0) = 0;
  ExpectOpenCvDistances(one, "a single zero pixel in a corner");
}

TEST(ChamferDistance, GivesOpenCvsDistancesInsideSuperpixelsOfARealFrame) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  auto image = ReadImageFile(testing::SharedDataPath("aerial/brighton_beach/DJI_0018.jpg"));
  ASSERT_TRUE(image.has_value());
  const cv::Mat bgr(image->height, image->width, CV_8UC3, image->pixels.data());
  for (const int size : {12, 40}) {
    cv::Mat labels;
    SlicSuperpixels().Run(bgr, size, 10.0f, 3, 25, &labels);
    // Zero on both sides of every label boundary, as the region depths are measured.
    cv::Mat zeros(labels.size(), CV_8U, cv::Scalar(255));
    for (int y = 0; y < labels.rows; ++y) {
      for (int x = 0; x < labels.cols; ++x) {
        const int l = labels.at<std::int32_t>(y, x);
        if (x + 1 < labels.cols && labels.at<std::int32_t>(y, x + 1) != l) {
          zeros.at<std::uint8_t>(y, x) = zeros.at<std::uint8_t>(y, x + 1) = 0;
        }
        if (y + 1 < labels.rows && labels.at<std::int32_t>(y + 1, x) != l) {
          zeros.at<std::uint8_t>(y, x) = zeros.at<std::uint8_t>(y + 1, x) = 0;
        }
      }
    }
    ExpectOpenCvDistances(zeros, "superpixels of " + std::to_string(size) + " px");
  }
}

}  // namespace
}  // namespace aeroasis::feature_detail
