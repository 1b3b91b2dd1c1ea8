#include "aeroasis/vehicle/image_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
// jpeglib.h needs FILE and size_t declared before it (<cstdio> above).
#include <jpeglib.h>
// The message codes, for telling corrupt-data warnings apart.
#include <jerror.h>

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

// The largest image read, in pixels: twice a 48-megapixel camera frame, the largest aerial frames
// we know of. A header claiming more is refused before anything is allocated, so a hostile or
// damaged file cannot make a decode take gigabytes (OpenCV's own limit, 2^30 pixels, allows ~3 GB
// of colour pixels plus the decoder's buffers).
constexpr std::uint64_t kMaxImagePixels = 100'000'000;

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

// libjpeg reports damaged entropy-coded data (a truncated or overwritten scan) as warnings and
// goes on, filling what it could not decode with grey; these are the warnings that mean the
// pixels are not the camera's. The others (an unknown JFIF revision or Adobe transform, a bad ICC
// marker) are about metadata.
bool IsCorruptDataWarning(int code) {
  switch (code) {
    case JWRN_ARITH_BAD_CODE:
    case JWRN_BOGUS_PROGRESSION:
    case JWRN_EXTRANEOUS_DATA:
    case JWRN_HIT_MARKER:
    case JWRN_HUFF_BAD_CODE:
    case JWRN_JPEG_EOF:
    case JWRN_MUST_RESYNC:
    case JWRN_NOT_SEQUENTIAL:
      return true;
    default:
      return false;
  }
}

struct JpegErrors {
  jpeg_error_mgr manager;  // first: libjpeg hands back a pointer to it
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
  bool corrupt;
};

[[noreturn]] void OnJpegError(j_common_ptr cinfo) {
  auto* errors = reinterpret_cast<JpegErrors*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, errors->message);
  std::longjmp(errors->jump, 1);
}

void OnJpegMessage(j_common_ptr cinfo, int level) {
  auto* errors = reinterpret_cast<JpegErrors*>(cinfo->err);
  if (level >= 0 || errors->corrupt || !IsCorruptDataWarning(cinfo->err->msg_code)) return;
  (*cinfo->err->format_message)(cinfo, errors->message);
  errors->corrupt = true;
}

// Decodes a JPEG with libjpeg itself, so that its corrupt-data warnings are seen (OpenCV's decoder
// only prints them). A grey file gives 1 channel, a colour one 3 in BGR order, as cv::imdecode
// with IMREAD_UNCHANGED does; `*image` is left empty for CMYK files, which the caller hands to
// OpenCV once this pass has checked their data. Returns the problem, or an empty string. Only
// plain data lives in this frame: libjpeg leaves it by longjmp.
std::string DecodeJpeg(const std::vector<std::uint8_t>& bytes, Image* image) {
  jpeg_decompress_struct cinfo;
  JpegErrors errors;
  cinfo.err = jpeg_std_error(&errors.manager);
  errors.manager.error_exit = OnJpegError;
  errors.manager.emit_message = OnJpegMessage;
  errors.message[0] = '\0';
  errors.corrupt = false;
  if (setjmp(errors.jump) != 0) {
    jpeg_destroy_decompress(&cinfo);
    return errors.message;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&cinfo, TRUE);
  if (static_cast<std::uint64_t>(cinfo.image_width) * cinfo.image_height > kMaxImagePixels) {
    std::snprintf(errors.message, sizeof errors.message,
                  "%ux%u pixels, more than the %llu accepted", cinfo.image_width,
                  cinfo.image_height, static_cast<unsigned long long>(kMaxImagePixels));
    jpeg_destroy_decompress(&cinfo);
    return errors.message;
  }
  const bool cmyk = cinfo.jpeg_color_space == JCS_CMYK || cinfo.jpeg_color_space == JCS_YCCK;
  const bool grey = cinfo.jpeg_color_space == JCS_GRAYSCALE;
  cinfo.out_color_space = cmyk ? JCS_CMYK : (grey ? JCS_GRAYSCALE : JCS_EXT_BGR);
  jpeg_start_decompress(&cinfo);
  const auto width = static_cast<std::size_t>(cinfo.output_width);
  const auto channels = static_cast<std::size_t>(cinfo.output_components);
  std::vector<std::uint8_t>& pixels = image->pixels;
  pixels.resize(width * cinfo.output_height * channels);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = pixels.data() + cinfo.output_scanline * width * channels;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  image->width = static_cast<int>(cinfo.output_width);
  image->height = static_cast<int>(cinfo.output_height);
  image->channels = static_cast<int>(channels);
  jpeg_destroy_decompress(&cinfo);
  if (errors.corrupt) return errors.message;
  if (cmyk) *image = Image{};
  return "";
}

}  // namespace

Result<Image> ReadImageFile(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return Fail(fmt::format("{}: cannot open the image", file));
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
  if (in.bad()) return Fail(fmt::format("{}: read error", file));
  // A JPEG is told by its content (the start-of-image marker), whatever the file is called.
  const bool jpeg = bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xD8;
  const std::string ext = LowerExtension(file);
  if (jpeg || ext == ".jpg" || ext == ".jpeg") {
    if (const auto problem = JpegStructureProblem(bytes)) {
      return Fail(fmt::format("{}: corrupt JPEG: {}", file, *problem));
    }
    Image image;
    if (const std::string problem = DecodeJpeg(bytes, &image); !problem.empty()) {
      return Fail(fmt::format("{}: corrupt JPEG: {}", file, problem));
    }
    if (!image.empty()) return image;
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
  if (is_png) {
    // The IHDR chunk comes first: width and height, big-endian, at bytes 16-23.
    if (bytes.size() < 24) return Fail(fmt::format("{}: corrupt PNG: no image header", file));
    auto be32 = [&](std::size_t at) {
      return std::uint64_t{bytes[at]} << 24 | std::uint64_t{bytes[at + 1]} << 16 |
             std::uint64_t{bytes[at + 2]} << 8 | std::uint64_t{bytes[at + 3]};
    };
    const std::uint64_t width = be32(16), height = be32(20);
    if (width * height > kMaxImagePixels) {
      return Fail(fmt::format("{}: {}x{} pixels, more than the {} accepted", file, width, height,
                              kMaxImagePixels));
    }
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
