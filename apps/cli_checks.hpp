#pragma once
// Range checks for numbers given on the command line, shared by every subcommand and worded like
// the YAML reader's: "--duration: expected a number in [1, 1e+07] s, got 'nan'". Each check reads
// the option's text before CLI11 converts it, so NaN, infinity, a fraction for a whole number and a
// minus sign on a seed (which the conversion would wrap to 2^64-1) are refused, never converted.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

namespace aeroasis::apps {

// A finite number in [min, max]; `unit` (e.g. "s") is named in the error.
CLI::Validator NumberIn(double min, double max, const std::string& unit = "");
// A whole number in [min, max], written in decimal digits with an optional sign.
CLI::Validator WholeNumberIn(std::int64_t min, std::int64_t max);
// A random seed: decimal digits only, 0 to 2^64-1.
CLI::Validator SeedNumber();
// One of these words, exactly.
CLI::Validator OneOf(std::vector<std::string> words);

}  // namespace aeroasis::apps
