# The onboard autonomy loop: the whole onboard stack (navigation, science, planner, executive,
# store and downlink, uplink) driven by a Vehicle and the simulated clock.
find_package(Threads REQUIRED)
aeroasis_module(mission
  PUBLIC_DEPS aeroasis::core aeroasis::vehicle aeroasis::sim aeroasis::planning aeroasis::exec aeroasis::data
              aeroasis::analysis aeroasis::uplink
  PRIVATE_DEPS aeroasis::perception aeroasis::report fmt::fmt spdlog::spdlog Threads::Threads)
# The embedded scenarios: each scenarios/<name>.yaml becomes a string in the library, so
# `aeroasis fly --scenario field-demo` works from any directory.
include(${PROJECT_SOURCE_DIR}/core/embed_scenarios.cmake)
aeroasis_embed_texts(aeroasis_mission EmbeddedScenarioTexts scenarios/*.yaml)
