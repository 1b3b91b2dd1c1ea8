// An image file, as replay (navigation frames), `analyze` and `signatures learn` decode it:
// ReadImageFile, which checks a JPEG's marker structure and then decodes with OpenCV. Input that
// starts like a JPEG is written as frame.jpg (the structure check applies), anything else as
// frame.png (the decoder alone judges it).
#include "aeroasis/vehicle/image_io.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const aeroasis::fuzz::ScratchFolder folder("image");
  const bool jpeg = size >= 2 && data[0] == 0xFF && data[1] == 0xD8;
  const auto path = folder.path() / (jpeg ? "frame.jpg" : "frame.png");
  aeroasis::fuzz::WriteBytes(path, data, size);
  (void)aeroasis::ReadImageFile(path.string());
  return 0;
}
