#pragma once
#include <string>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

// The whole content of the file at `path`. The error names the path and says why: it cannot be
// opened (the system's reason), it is a folder where a file is expected, or reading failed.
Result<std::string> ReadWholeFile(const std::string& path);

}  // namespace aeroasis
