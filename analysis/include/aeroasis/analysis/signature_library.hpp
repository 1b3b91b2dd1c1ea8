#pragma once
// The signature sets built into the binary (analysis/signatures/*.yaml, embedded at build time,
// so `mission.signatures: titan-units` works from any directory), and loading a set by name or
// from a file.
//
//   mojave-units  the units of a generated "mojave" terrain seen by the science camera at about
//                 400 m above ground (bench/analysis_terrain_signatures learned them);
//   titan-units   the units of a generated "titan" terrain seen at about 6 km.
#include <string>
#include <vector>

#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

// Names of the embedded signature sets, sorted.
std::vector<std::string> EmbeddedSignatureSetNames();

// The embedded set of that name, parsed and validated (source "embedded:<name>"); otherwise the
// signature file at that path. Errors: neither an embedded name nor a readable file (the message
// lists the embedded names), or a file ParseSignatures rejects.
Result<SignatureSet> LoadSignatureSet(const std::string& name_or_path);

}  // namespace aeroasis
