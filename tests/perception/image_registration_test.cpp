// Image registration: the homography against ground truth on a real pair, the quality gate
// rejecting what must not be trusted, and input errors naming the image.
#include "aeroasis/perception/image_registration.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "common/shared_data.hpp"

namespace aeroasis {
namespace {

// The graffiti wall seen 40 degrees apart is no down-looking sequence: strong perspective and
// shear are real there, so the plausibility bounds are opened up for this pair only.
RegistrationOptions GraffitiOptions() {
  RegistrationOptions o;
  o.method = KeypointMethod::kSift;
  o.max_side_px = 800;  // full resolution
  o.fine_sift_scale = 1.0;
  // No CLAHE: it maps each tile's intensities differently in the two views and so moves
  // keypoints a little; on faint fields that is worth the keypoints it brings, on a contrasty
  // wall it only costs accuracy (about 2 px at the corners with it, about 1 without).
  o.clahe_clip_limit = 0;
  o.sift_contrast_threshold = 0.04;  // OpenCV's default: a wall of graffiti is not faint
  o.max_sift_keypoints = 4000;
  o.min_scale = 0.3;
  o.max_scale = 3.0;
  o.max_anisotropy = 3.0;
  o.max_scale_variation = 4.0;
  return o;
}

Eigen::Matrix3d ReadGroundTruth(const std::string& path) {
  cv::FileStorage fs(path, cv::FileStorage::READ);
  cv::Mat h;
  fs["H13"] >> h;
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = h.at<double>(r, c);
  return e;
}

double MaxCornerErrorPx(const Eigen::Matrix3d& estimated, const Eigen::Matrix3d& truth, int w,
                        int h) {
  double worst = 0;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w - 1, 0),
                                   Eigen::Vector2d(0, h - 1), Eigen::Vector2d(w - 1, h - 1)}) {
    worst = std::max(worst, (ApplyHomography(estimated, c) - ApplyHomography(truth, c)).norm());
  }
  return worst;
}

TEST(ImageRegistration, GraffitiHomographyMatchesGroundTruthWithinThreePixelsAtTheCorners) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/opencv_samples");
  const std::string dir = testing::SharedDataPath("aerial/opencv_samples");
  auto a = ReadImageFile(dir + "/graf1.png");
  auto b = ReadImageFile(dir + "/graf3.png");
  ASSERT_TRUE(a && b);
  auto r = RegisterImages(*a, *b, GraffitiOptions());
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->accepted()) << r->reason;
  const Eigen::Matrix3d truth = ReadGroundTruth(dir + "/H1to3p.xml");
  const double error = MaxCornerErrorPx(r->homography_b_from_a, truth, a->width, a->height);
  EXPECT_LT(error, 3.0) << "inliers " << r->inliers << " rms " << r->rms_px;
  RecordProperty("corner_error_px", std::to_string(error));
  EXPECT_GE(r->inliers, 50);
}

// A synthetic textured scene and a known similarity: the estimate reproduces it and the gate's
// measures (scale, rotation) read it back.
Image TexturedImage(int w, int h, std::uint64_t seed) {
  cv::Mat m(h, w, CV_8UC1);
  Rng rng(seed);
  m.setTo(90);
  for (int i = 0; i < 400; ++i) {
    const cv::Point c(rng.UniformInt(0, w - 1), rng.UniformInt(0, h - 1));
    cv::circle(m, c, rng.UniformInt(2, 14), cv::Scalar(rng.UniformInt(0, 255)), cv::FILLED);
  }
  cv::GaussianBlur(m, m, cv::Size(3, 3), 0.8);
  Image img;
  img.width = w;
  img.height = h;
  img.channels = 1;
  img.pixels.assign(m.datastart, m.dataend);
  return img;
}

Image Warp(const Image& src, const Eigen::Matrix3d& h) {
  const cv::Mat in(src.height, src.width, CV_8UC1, const_cast<std::uint8_t*>(src.pixels.data()));
  cv::Mat hm(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) hm.at<double>(r, c) = h(r, c);
  cv::Mat out;
  cv::warpPerspective(in, out, hm, in.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  Image img = src;
  img.pixels.assign(out.datastart, out.dataend);
  return img;
}

Eigen::Matrix3d Similarity(double scale, double rotation_deg, double tx, double ty, int w, int h) {
  const double t = rotation_deg * 3.14159265358979323846 / 180.0;
  Eigen::Matrix3d about_centre = Eigen::Matrix3d::Identity();
  about_centre.topLeftCorner<2, 2>() << scale * std::cos(t), -scale * std::sin(t),
      scale * std::sin(t), scale * std::cos(t);
  Eigen::Matrix3d to = Eigen::Matrix3d::Identity();
  to.topRightCorner<2, 1>() << (w - 1) / 2.0 + tx, (h - 1) / 2.0 + ty;
  Eigen::Matrix3d from = Eigen::Matrix3d::Identity();
  from.topRightCorner<2, 1>() << -(w - 1) / 2.0, -(h - 1) / 2.0;
  return to * about_centre * from;
}

TEST(ImageRegistration, RecoversAKnownRotationScaleAndShift) {
  const Image a = TexturedImage(640, 480, 7);
  const Eigen::Matrix3d truth = Similarity(1.1, 25.0, 40, -30, 640, 480);
  const Image b = Warp(a, truth);
  RegistrationOptions options;
  auto r = RegisterImages(a, b, options);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->accepted()) << r->reason;
  // ORB works on a 512-px copy (orb_scale): its corners are good to about a pixel there.
  EXPECT_LT(MaxCornerErrorPx(r->homography_b_from_a, truth, 640, 480), 2.0);
  EXPECT_NEAR(r->scale, 1.1, 0.01);
  EXPECT_NEAR(r->rotation_deg, 25.0, 0.3);
  EXPECT_LT(r->rms_px, 2.0);  // ORB corners are localised to about a pixel
}

TEST(ImageRegistration, RejectsUnrelatedFramesWithAReason) {
  const Image a = TexturedImage(640, 480, 1);
  const Image b = TexturedImage(640, 480, 2);
  auto r = RegisterImages(a, b, RegistrationOptions{});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_FALSE(r->accepted());
  EXPECT_FALSE(r->reason.empty());
  // Both keypoint kinds were tried, and the reason says what each found.
  EXPECT_NE(r->reason.find("orb:"), std::string::npos) << r->reason;
  EXPECT_NE(r->reason.find("sift:"), std::string::npos) << r->reason;
}

TEST(ImageRegistration, GuidedRegistrationFollowsAGoodPredictionAndRefusesUnrelatedFrames) {
  const Image a = TexturedImage(640, 480, 7);
  const Eigen::Matrix3d truth = Similarity(1.05, 10.0, 60, 20, 640, 480);
  const Image b = Warp(a, truth);
  RegistrationOptions options;
  auto ka = ExtractKeypoints(a, options);
  auto kb = ExtractKeypoints(b, options);
  ASSERT_TRUE(ka && kb);
  // A prediction 30 px and 2 degrees off the truth, inside the search radius.
  const Eigen::Matrix3d near = Similarity(1.05, 12.0, 90, 20, 640, 480);
  const Registration r = RegisterFramesGuided(*ka, *kb, near, options);
  ASSERT_TRUE(r.accepted()) << r.reason;
  EXPECT_TRUE(r.guided);
  EXPECT_LT(MaxCornerErrorPx(r.homography_b_from_a, truth, 640, 480), 2.0);
  // The same prediction between unrelated frames finds nothing to trust.
  const Image c = TexturedImage(640, 480, 2);
  auto kc = ExtractKeypoints(c, options);
  ASSERT_TRUE(kc);
  const Registration unrelated = RegisterFramesGuided(*ka, *kc, near, options);
  EXPECT_FALSE(unrelated.accepted());
  EXPECT_NE(unrelated.reason.find("guided"), std::string::npos) << unrelated.reason;
}

TEST(ImageRegistration, RejectsAFeaturelessFrame) {
  const Image a = TexturedImage(640, 480, 3);
  Image flat = a;
  std::fill(flat.pixels.begin(), flat.pixels.end(), 128);
  auto r = RegisterImages(a, flat, RegistrationOptions{});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->status, RegistrationStatus::kTooFewKeypoints) << r->reason;
}

TEST(ImageRegistration, GateRejectsAMirroredPair) {
  const Image a = TexturedImage(640, 480, 4);
  Eigen::Matrix3d mirror = Eigen::Matrix3d::Identity();
  mirror(0, 0) = -1;
  mirror(0, 2) = 639;
  const Image b = Warp(a, mirror);
  RegistrationOptions options;
  options.method = KeypointMethod::kSift;
  auto r = RegisterImages(a, b, options);
  ASSERT_TRUE(r) << r.error().message;
  // SIFT descriptors are not mirror-invariant, so few matches survive; whatever survives must
  // not produce an accepted registration.
  EXPECT_FALSE(r->accepted());
}

TEST(ImageRegistration, GateRejectsAnImplausibleScaleChange) {
  const Image a = TexturedImage(640, 480, 5);
  const Eigen::Matrix3d zoom = Similarity(1.6, 0, 0, 0, 640, 480);
  const Image b = Warp(a, zoom);
  RegistrationOptions options;
  options.max_scale = 1.4;
  auto r = RegisterImages(a, b, options);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->status, RegistrationStatus::kImplausibleHomography) << r->reason;
  EXPECT_NE(r->reason.find("scale"), std::string::npos) << r->reason;
}

TEST(ImageRegistration, NamesTheImageWhenItIsUnusable) {
  Image bad;
  bad.width = 10;
  bad.height = 10;
  bad.channels = 2;
  auto k = ExtractKeypoints(bad, RegistrationOptions{}, "IMG_0001.jpg");
  ASSERT_FALSE(k);
  EXPECT_NE(k.error().message.find("IMG_0001.jpg"), std::string::npos);
}

// Seneca's bare soil in near-infrared: IMG_0484 -> IMG_0485 overlaps by most of a frame, yet
// neither ORB nor coarse SIFT finds 20 consistent matches there. Fine SIFT, at its default
// scale (560 px, not the registration image's 800), does.
TEST(ImageRegistration, SenecaFaintPairRegistersOnlyWithFineSiftAtItsDefaultScale) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  const std::string dir = testing::SharedDataPath("aerial/seneca_a");
  auto a = ReadImageFile(dir + "/IMG_0484.jpg");
  auto b = ReadImageFile(dir + "/IMG_0485.jpg");
  ASSERT_TRUE(a && b);
  RegistrationOptions options;
  ASSERT_LT(options.fine_sift_scale, 1.0);
  ASSERT_TRUE(options.fine_sift_fallback);
  auto r = RegisterImages(*a, *b, options);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->accepted()) << r->reason;
  EXPECT_EQ(r->method_used, KeypointMethod::kSift);
  EXPECT_EQ(r->tier_used, KeypointTier::kSift);
  EXPECT_EQ(r->tiers_tried,
            (std::vector<KeypointTier>{KeypointTier::kOrb, KeypointTier::kCoarseSift,
                                       KeypointTier::kSift}));
  EXPECT_GE(r->inliers, options.min_inliers);
  // Down-looking frames one second apart: nearly the same scale.
  EXPECT_NEAR(r->scale, 1.0, 0.15);

  // Without the coarse tier the pair goes from ORB straight to fine SIFT, to the same result.
  RegistrationOptions no_coarse = options;
  no_coarse.coarse_sift_attempt = false;
  auto direct = RegisterImages(*a, *b, no_coarse);
  ASSERT_TRUE(direct) << direct.error().message;
  ASSERT_TRUE(direct->accepted()) << direct->reason;
  EXPECT_EQ(direct->tiers_tried,
            (std::vector<KeypointTier>{KeypointTier::kOrb, KeypointTier::kSift}));
  EXPECT_EQ(direct->inliers, r->inliers);
  EXPECT_TRUE(direct->homography_b_from_a.isApprox(r->homography_b_from_a, 1e-12));

  options.fine_sift_fallback = false;
  auto without = RegisterImages(*a, *b, options);
  ASSERT_TRUE(without) << without.error().message;
  EXPECT_FALSE(without->accepted());
  EXPECT_NE(without->reason.find("coarse-sift"), std::string::npos) << without->reason;

  // Neither fallback: ORB alone, named as the only attempt.
  options.coarse_sift_attempt = false;
  auto orb_only = RegisterImages(*a, *b, options);
  ASSERT_TRUE(orb_only) << orb_only.error().message;
  EXPECT_FALSE(orb_only->accepted());
  EXPECT_EQ(orb_only->tiers_tried, std::vector<KeypointTier>{KeypointTier::kOrb});
  EXPECT_EQ(orb_only->reason.find("sift"), std::string::npos) << orb_only->reason;
}

TEST(ImageRegistration, OptionsValidationNamesTheField) {
  RegistrationOptions o;
  o.ratio_test = 1.5;
  const auto v = o.Validate();
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("ratio_test"), std::string::npos);
}

}  // namespace
}  // namespace aeroasis
