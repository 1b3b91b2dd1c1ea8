#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "aeroasis/core/result.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

// Decodes a JPEG/PNG file into an Image (1 channel if the file is grey, else 3-channel BGR). An
// unreadable or corrupt file is an error naming it.
Result<Image> ReadImageFile(const std::string& path);

// Writes an image atomically (temp file, fsync, rename): the path holds either the old content or
// the whole new image, never a torn file. The format follows the extension (.jpg, .png).
Status WriteImageFile(const Image& image, const std::string& path, int jpeg_quality = 92);

// Encodes an image in memory as `extension` (".jpg" or ".png"): a data product's payload.
// `name` identifies the image in errors (a malformed image, an unknown format).
Result<std::vector<std::uint8_t>> EncodeImage(const Image& image, const std::string& extension,
                                              const std::string& name, int jpeg_quality = 92);

}  // namespace aeroasis
