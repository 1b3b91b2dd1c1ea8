// The place-recognition index (perception/place_recognition.hpp) on real frames: a frame over
// ground an indexed keyframe saw is found among the keyframes that really overlap it, even after
// the aircraft turned back (Seneca A's closing leg crosses its earlier lines at 110-140 degrees
// to them); frames of other sites are not found; the answer depends on the frames only.
#include "aeroasis/perception/place_recognition.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "aeroasis/vehicle/image_io.hpp"
#include "common/shared_data.hpp"

namespace aeroasis {
namespace {

FrameKeypoints Keypoints(const std::string& relative) {
  auto image = ReadImageFile(testing::SharedDataPath(relative));
  EXPECT_TRUE(image) << image.error().message;
  if (!image) return {};
  auto keypoints = ExtractKeypoints(*image, RegistrationOptions{}, relative);
  EXPECT_TRUE(keypoints) << keypoints.error().message;
  return keypoints ? std::move(*keypoints) : FrameKeypoints{};
}

std::string SenecaFrame(int index) {
  return fmt::format("aerial/seneca_a/IMG_{:04d}.jpg", 474 + index);
}

// Seneca A's IMG_0474 .. IMG_0498 (its first three lines and two turnarounds) under ids 0-24.
PlaceIndex SenecaIndex(const PlaceRecognitionOptions& options = {}) {
  PlaceIndex index(options);
  for (int i = 0; i <= 24; ++i) EXPECT_TRUE(index.Add(i, Keypoints(SenecaFrame(i)))) << i;
  return index;
}

std::string Describe(const std::vector<PlaceCandidate>& candidates) {
  std::string s;
  for (const PlaceCandidate& c : candidates) s += fmt::format(" {}:{}", c.keyframe_id, c.votes);
  return s;
}

// Votes at the defaults (bits 48, ratio 0.8) measured when they were chosen: a keyframe over
// the same ground 35-180, frames of other sites at most 7; min_votes is 15.
TEST(PlaceIndex, FindsTheKeyframesOverTheSameGroundAfterTheAircraftTurnedBack) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  const PlaceIndex index = SenecaIndex();
  ASSERT_EQ(index.size(), 25);
  // The closing leg, flying south-east: IMG_0511 crosses the second line 20 m from IMG_0491 and
  // IMG_0492 (flown north-east 2 minutes earlier), IMG_0512 and IMG_0513 the first line 23-52 m
  // from IMG_0478 and IMG_0479 (3.5 minutes earlier); by the recorded GPS.
  const struct {
    int query;
    std::vector<int> overlapping;
  } kCases[] = {{37, {17, 18}}, {38, {4, 5}}, {39, {4, 5}}};
  for (const auto& c : kCases) {
    const auto found = index.Query(Keypoints(SenecaFrame(c.query)), 3);
    ASSERT_FALSE(found.empty()) << SenecaFrame(c.query);
    EXPECT_TRUE(std::find(c.overlapping.begin(), c.overlapping.end(), found.front().keyframe_id) !=
                c.overlapping.end())
        << SenecaFrame(c.query) << ":" << Describe(found);
    // Well clear of chance, not just over the line.
    EXPECT_GE(found.front().votes, 2 * index.options().min_votes) << Describe(found);
  }
}

TEST(PlaceIndex, DoesNotFindFramesOfGroundItNeverSaw) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  AEROASIS_REQUIRE_SHARED_DATA("aerial/brighton_beach");
  AEROASIS_REQUIRE_SHARED_DATA("aerial/caliterra");
  const PlaceIndex index = SenecaIndex();
  for (const char* other :
       {"aerial/brighton_beach/DJI_0018.jpg", "aerial/brighton_beach/DJI_0025.jpg",
        "aerial/caliterra/IMG_9354.jpg", "aerial/caliterra/IMG_9370.jpg"}) {
    const auto found = index.Query(Keypoints(other), 25);
    EXPECT_TRUE(found.empty()) << other << ":" << Describe(found);
  }
}

TEST(PlaceIndex, AnswersDependOnTheFramesOnly) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  const PlaceIndex a = SenecaIndex();
  const PlaceIndex b = SenecaIndex();
  EXPECT_EQ(a.memory_bytes(), b.memory_bytes());
  for (int q : {36, 37, 38}) {
    const FrameKeypoints k = Keypoints(SenecaFrame(q));
    const auto first = a.Query(k, 25);
    const auto again = a.Query(k, 25);
    const auto other = b.Query(Keypoints(SenecaFrame(q)), 25);
    ASSERT_FALSE(first.empty());
    EXPECT_EQ(Describe(first), Describe(again));
    EXPECT_EQ(Describe(first), Describe(other));
  }
}

TEST(PlaceIndex, DropsKeyframesRemovedAndThoseBeyondItsCapacity) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  PlaceRecognitionOptions options;
  options.max_keyframes = 3;
  PlaceIndex index(options);
  for (int i : {16, 17, 18, 19}) ASSERT_TRUE(index.Add(i, Keypoints(SenecaFrame(i))));
  EXPECT_EQ(index.size(), 3);  // 16 left
  index.Remove(18);
  EXPECT_EQ(index.size(), 2);
  const auto found = index.Query(Keypoints(SenecaFrame(37)), 25);
  ASSERT_FALSE(found.empty());
  EXPECT_EQ(found.front().keyframe_id, 17);  // 18 (the best) removed, 16 beyond the capacity
  for (const PlaceCandidate& c : found) EXPECT_TRUE(c.keyframe_id == 17 || c.keyframe_id == 19);
}

TEST(PlaceRecognitionOptions, RejectsOutOfRangeValuesNamingTheField) {
  PlaceRecognitionOptions o;
  EXPECT_TRUE(o.Validate());
  o.ratio_test = 1.5;
  auto s = o.Validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("ratio_test"), std::string::npos);
  o = {};
  o.min_votes = 0;
  s = o.Validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("min_votes"), std::string::npos);
}

}  // namespace
}  // namespace aeroasis
