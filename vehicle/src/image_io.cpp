#include "aeroasis/vehicle/image_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <vector>

#include "aeroasis/core/atomic_file.hpp"

namespace aeroasis {
namespace {

std::string LowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool IsRestartMarker(std::uint8_t marker) { return marker >= 0xD0 && marker <= 0xD7; }

// Walks the JPEG marker structure up to the end-of-image marker. libjpeg decodes a truncated
// file "successfully" with the missing rows filled grey, so a decoder's success alone would let a
// half-written frame into image-based navigation. Returns what is wrong, or nullopt.
std::optional<std::string> JpegStructureProblem(const std::vector<std::uint8_t>& b) {
  const std::size_t n = b.size();
  if (n < 4 || b[0] != 0xFF || b[1] != 0xD8) return "not a JPEG (no start-of-image marker)";
  const std::string truncated = "truncated (ends before the end-of-image marker)";
  std::size_t i = 2;
  while (true) {
    if (i >= n) return truncated;
    if (b[i] != 0xFF) return fmt::format("expected a JPEG marker at byte {}", i);
    while (i < n && b[i] == 0xFF) ++i;  // fill bytes before a marker
    if (i >= n) return truncated;
    const std::uint8_t marker = b[i++];
    if (marker == 0xD9) return std::nullopt;
    if (IsRestartMarker(marker) || marker == 0x01) continue;  // markers without a payload
    if (marker == 0x00 || marker == 0xD8) {
      return fmt::format("unexpected JPEG marker 0x{:02X} at byte {}", marker, i - 1);
    }
    if (i + 2 > n) return truncated;
    const std::size_t length = (static_cast<std::size_t>(b[i]) << 8) | b[i + 1];
    if (length < 2) return fmt::format("bad JPEG segment length at byte {}", i);
    if (i + length > n) return truncated;
    i += length;
    if (marker == 0xDA) {
      // Entropy-coded data: 0xFF appears only stuffed (FF 00) or as a restart marker; anything
      // else ends the scan.
      while (true) {
        if (i + 1 >= n) return truncated;
        if (b[i] == 0xFF && b[i + 1] != 0x00 && !IsRestartMarker(b[i + 1])) break;
        ++i;
      }
    }
  }
}

}  // namespace

Result<Image> ReadImageFile(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return Fail(fmt::format("{}: cannot open the image", file));
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
  if (in.bad()) return Fail(fmt::format("{}: read error", file));
  const std::string ext = LowerExtension(file);
  if (ext == ".jpg" || ext == ".jpeg") {
    if (const auto problem = JpegStructureProblem(bytes)) {
      return Fail(fmt::format("{}: corrupt JPEG: {}", file, *problem));
    }
  }
  // Only the formats aeroasis writes and flies with reach the decoder: imdecode would otherwise
  // try every codec it was built with, and one of them (GDCM's DICOM reader, through GDAL)
  // aborts the process on a malformed file instead of failing.
  constexpr std::uint8_t kPngSignature[] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  const bool is_jpeg = bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xD8;
  const bool is_png = bytes.size() >= sizeof(kPngSignature) &&
                      std::equal(std::begin(kPngSignature), std::end(kPngSignature), bytes.begin());
  if (!is_jpeg && !is_png) {
    return Fail(fmt::format("{}: not a JPEG or PNG image (the formats aeroasis reads)", file));
  }
  cv::Mat mat;
  try {
    // IMREAD_UNCHANGED keeps a grey file grey and ignores the EXIF orientation tag, so the pixels
    // are the ones the intrinsics were measured on.
    mat = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return Fail(fmt::format("{}: corrupt image: {}", file, e.what()));
  }
  if (mat.empty()) return Fail(fmt::format("{}: corrupt image: the decoder rejected it", file));
  if (mat.depth() != CV_8U || (mat.channels() != 1 && mat.channels() != 3)) {
    return Fail(
        fmt::format("{}: expected an 8-bit grey or colour image, got {} channels of depth {}", file,
                    mat.channels(), mat.depth()));
  }
  if (!mat.isContinuous()) mat = mat.clone();
  Image image;
  image.width = mat.cols;
  image.height = mat.rows;
  image.channels = mat.channels();
  image.pixels.assign(mat.data, mat.data + mat.total() * mat.elemSize());
  return image;
}

Result<std::vector<std::uint8_t>> EncodeImage(const Image& image, const std::string& extension,
                                              const std::string& name, int jpeg_quality) {
  if (image.empty() || (image.channels != 1 && image.channels != 3) ||
      image.pixels.size() !=
          static_cast<std::size_t>(image.width) * image.height * image.channels) {
    return Fail(
        fmt::format("{}: refusing to encode a malformed image ({}x{}, {} channels, {} bytes)", name,
                    image.width, image.height, image.channels, image.pixels.size()));
  }
  // cv::Mat over the caller's buffer without copying; imencode only reads it.
  const cv::Mat mat(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
                    const_cast<std::uint8_t*>(image.pixels.data()));
  std::vector<int> params;
  if (extension == ".jpg" || extension == ".jpeg")
    params = {cv::IMWRITE_JPEG_QUALITY, jpeg_quality};
  std::vector<std::uint8_t> bytes;
  try {
    if (!cv::imencode(extension, mat, bytes, params)) {
      return Fail(fmt::format("{}: cannot encode the image as '{}'", name, extension));
    }
  } catch (const cv::Exception& e) {
    return Fail(fmt::format("{}: cannot encode the image: {}", name, e.what()));
  }
  return bytes;
}

Status WriteImageFile(const Image& image, const std::string& path, int jpeg_quality) {
  const std::string ext = LowerExtension(path);
  auto bytes = EncodeImage(image, ext.empty() ? ".png" : ext, path, jpeg_quality);
  if (!bytes) return tl::unexpected(bytes.error());
  return WriteFileAtomically(path, bytes->data(), bytes->size());
}

}  // namespace aeroasis
