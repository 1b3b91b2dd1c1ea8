// Reading images from outside: a damaged JPEG is an error naming the file, never pixels that
// libjpeg made up; good files decode to exactly what OpenCV gives.
#include "aeroasis/vehicle/image_io.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

class ImageIoTest : public ::testing::Test {
 protected:
  // A textured frame, so that its scan data is long enough to cut in the middle.
  static std::vector<std::uint8_t> TexturedJpeg(int channels) {
    Image image;
    image.width = 320;
    image.height = 240;
    image.channels = channels;
    Rng rng(7);
    for (int i = 0; i < image.width * image.height * channels; ++i) {
      image.pixels.push_back(
          static_cast<std::uint8_t>(((i / channels) % 97) * 2 + rng.Uniform(0, 50)));
    }
    auto bytes = EncodeImage(image, ".jpg", "textured");
    EXPECT_TRUE(bytes);
    return bytes ? *bytes : std::vector<std::uint8_t>{};
  }
  std::string Write(const std::string& name, const std::vector<std::uint8_t>& bytes) {
    const fs::path path = dir_ / name;
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
    return path.string();
  }
  // The file cut at `fraction` of its length with an end-of-image marker put back: every marker
  // walk passes it, and libjpeg decodes it with only a warning.
  static std::vector<std::uint8_t> CutWithEndMarker(std::vector<std::uint8_t> bytes,
                                                    double fraction) {
    bytes.resize(static_cast<std::size_t>(fraction * static_cast<double>(bytes.size())));
    while (!bytes.empty() && bytes.back() == 0xFF) bytes.pop_back();  // no marker cut in half
    bytes.push_back(0xFF);
    bytes.push_back(0xD9);
    return bytes;
  }
  testing::UniqueTempDir temp_{"image_io"};
  fs::path dir_ = temp_.path();
};

TEST_F(ImageIoTest, AJpegCutShortWithItsEndMarkerPutBackIsCorrupt) {
  const std::string path = Write("cut.jpg", CutWithEndMarker(TexturedJpeg(3), 0.6));
  // OpenCV alone decodes it, grey where the data stopped: the silent wrong input.
  ASSERT_FALSE(cv::imread(path, cv::IMREAD_UNCHANGED).empty());
  auto image = ReadImageFile(path);
  ASSERT_FALSE(image);
  EXPECT_NE(image.error().message.find(path + ": corrupt JPEG"), std::string::npos)
      << image.error().message;
}

TEST_F(ImageIoTest, AJpegIsCheckedWhateverItsFileIsCalled) {
  const std::string path = Write("cut.png", CutWithEndMarker(TexturedJpeg(1), 0.5));
  auto image = ReadImageFile(path);
  ASSERT_FALSE(image);
  EXPECT_NE(image.error().message.find("corrupt JPEG"), std::string::npos) << image.error().message;
}

TEST_F(ImageIoTest, GoodJpegsDecodeToOpenCvsPixels) {
  std::vector<std::string> files = {Write("colour.jpg", TexturedJpeg(3)),
                                    Write("grey.jpg", TexturedJpeg(1))};
  const std::string real = testing::SharedDataPath("aerial/brighton_beach");
  if (fs::is_directory(real)) {
    for (const auto& entry : fs::directory_iterator(real)) {
      if (entry.path().extension() == ".jpg" || entry.path().extension() == ".JPG") {
        files.push_back(entry.path().string());
        break;
      }
    }
  }
  for (const std::string& file : files) {
    auto image = ReadImageFile(file);
    ASSERT_TRUE(image) << image.error().message;
    const cv::Mat expected = cv::imread(file, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(image->width, expected.cols) << file;
    ASSERT_EQ(image->height, expected.rows) << file;
    ASSERT_EQ(image->channels, expected.channels()) << file;
    ASSERT_TRUE(expected.isContinuous());
    EXPECT_TRUE(std::equal(image->pixels.begin(), image->pixels.end(), expected.data)) << file;
  }
}

}  // namespace
}  // namespace aeroasis

namespace aeroasis {
namespace {

// `bytes` with the frame header's height and width set to `height` x `width`: the JPEG's first
// start-of-frame segment, or the PNG's IHDR chunk (the pixel data stays that of the small image).
std::vector<std::uint8_t> ClaimingSize(std::vector<std::uint8_t> bytes, std::uint32_t width,
                                       std::uint32_t height) {
  if (bytes.size() > 24 && bytes[0] == 0x89) {  // PNG: IHDR width and height at bytes 16-23
    for (int k = 0; k < 4; ++k) {
      bytes[16 + k] = static_cast<std::uint8_t>(width >> (24 - 8 * k));
      bytes[20 + k] = static_cast<std::uint8_t>(height >> (24 - 8 * k));
    }
    return bytes;
  }
  for (std::size_t i = 2; i + 9 < bytes.size();) {
    const std::uint8_t marker = bytes[i + 1];
    if (marker >= 0xC0 && marker <= 0xC2) {
      bytes[i + 5] = static_cast<std::uint8_t>(height >> 8);
      bytes[i + 6] = static_cast<std::uint8_t>(height);
      bytes[i + 7] = static_cast<std::uint8_t>(width >> 8);
      bytes[i + 8] = static_cast<std::uint8_t>(width);
      return bytes;
    }
    i += 2 + (std::size_t{bytes[i + 2]} << 8 | bytes[i + 3]);
  }
  ADD_FAILURE() << "no frame header";
  return bytes;
}

// The image fuzzer found a 316-byte progressive JPEG claiming 16724x18756 pixels: decoding it took
// over 2 GB before libjpeg ran out of data. A header claiming more than the accepted pixels is an
// error naming the file and the size, before anything is allocated.
TEST_F(ImageIoTest, AHeaderClaimingMoreThanTheAcceptedPixelsIsRefusedBeforeDecoding) {
  Image small;
  small.width = 16;
  small.height = 16;
  small.channels = 3;
  small.pixels.assign(16 * 16 * 3, 128);
  for (const std::string ext : {".jpg", ".png"}) {
    auto bytes = EncodeImage(small, ext, "small");
    ASSERT_TRUE(bytes) << bytes.error().message;
    const std::string path = Write("huge" + ext, ClaimingSize(*bytes, 16724, 18756));
    auto image = ReadImageFile(path);
    ASSERT_FALSE(image) << ext;
    EXPECT_NE(image.error().message.find(path + ": "), std::string::npos) << image.error().message;
    EXPECT_NE(image.error().message.find("16724x18756 pixels"), std::string::npos)
        << image.error().message;
  }
}

}  // namespace
}  // namespace aeroasis
