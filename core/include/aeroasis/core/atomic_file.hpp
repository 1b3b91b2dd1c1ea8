#pragma once
#include <cstddef>
#include <string>
#include <string_view>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

// Writes bytes to a temporary name beside `path`, fsyncs and renames, so a reader (or a power cut)
// sees either the old file or the whole new one, never a torn one.
Status WriteFileAtomically(const std::string& path, const void* data, std::size_t size);
inline Status WriteFileAtomically(const std::string& path, std::string_view text) {
  return WriteFileAtomically(path, text.data(), text.size());
}

// fsyncs the folder `dir`, so that the entries created, renamed or removed in it (a file written
// atomically above, say) survive a power cut. Errors name the folder.
Status SyncDirectory(const std::string& dir);

}  // namespace aeroasis
