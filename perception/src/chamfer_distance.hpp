#pragma once
// Internal to the texture features: the distance of every pixel to the nearest zero pixel by the
// 3x3 chamfer (Borgefors) with OpenCV's weights for the Euclidean metric -- the values of
// cv::distanceTransform(src, dst, cv::DIST_L2, 3, CV_32F), bit for bit: the same fixed-point
// steps (0.955 and 1.3693 in 16.16), the same two raster passes and the same conversion to float.
// What differs is the loop: each row's steps from the row before are taken in vector lanes,
// leaving only the step along the row to run pixel by pixel.
#include <opencv2/core.hpp>

namespace aeroasis::feature_detail {

// `zeros` is CV_8U (0: a target pixel); writes CV_32F distances in pixels, (2^31 - 1) / 4 / 2^16
// where no zero pixel exists, as OpenCV does.
void ChamferDistance(const cv::Mat& zeros, cv::Mat* distance);

}  // namespace aeroasis::feature_detail
