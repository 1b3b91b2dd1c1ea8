// A goal file (`goals:` and its list), the text a scenario's mission.goals hands the planner.
#include "aeroasis/planning/goal.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)aeroasis::ParseGoalFile(aeroasis::fuzz::AsText(data, size), "goals.yaml");
  return 0;
}
