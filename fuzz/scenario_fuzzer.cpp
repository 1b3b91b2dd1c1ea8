// A scenario file as `aeroasis fly|sim --scenario FILE.yaml` reads it (LoadScenario parses the
// file's text with ParseScenario), then its mission goals as the mission reads them
// (mission/src/mission.cpp: ParseGoalFile of the scenario's goals).
#include "aeroasis/mission/scenario.hpp"
#include "aeroasis/planning/goal.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto scenario = aeroasis::ParseScenario(aeroasis::fuzz::AsText(data, size), "fuzz.yaml");
  if (scenario && !scenario->mission.goals_yaml.empty()) {
    (void)aeroasis::ParseGoalFile(scenario->mission.goals_yaml, scenario->source);
  }
  return 0;
}
