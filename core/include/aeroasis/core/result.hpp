#pragma once
// The one fallible-result type of aeroasis: anything from outside (a file, a scenario, a sensor
// reading, an uplinked goal) is checked and comes back as a Result whose error names the source,
// the field and what was expected. Broken invariants are asserts, never Results.
#include <string>
#include <tl/expected.hpp>
#include <utility>

namespace aeroasis {

struct Error {
  std::string message;
};

template <class T>
using Result = tl::expected<T, Error>;
using Status = Result<void>;

inline tl::unexpected<Error> Fail(std::string message) {
  return tl::unexpected<Error>(Error{std::move(message)});
}

inline Status Ok() { return {}; }

}  // namespace aeroasis
