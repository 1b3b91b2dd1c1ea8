#pragma once
// How a whole run of a tool ended (a campaign, a batch of images, a downlink pass): what the
// command line reports as its exit code (README.md, "Exit codes"). The log has said why.
namespace aeroasis {

enum class RunOutcome {
  kSucceeded,      // exit 0: everything asked for was done
  kFailedPartWay,  // exit 1: it ran, and something could not be made or written
  kRefusedInput,   // exit 2: bad input, refused before anything was done
};

}  // namespace aeroasis
