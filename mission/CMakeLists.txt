# The onboard autonomy loop: the whole onboard stack (navigation, science, planner, executive,
# store and downlink, uplink) driven by a Vehicle and the simulated clock.
find_package(Threads REQUIRED)
aeroasis_module(mission
  PUBLIC_DEPS aeroasis::core aeroasis::vehicle aeroasis::sim aeroasis::planning aeroasis::exec aeroasis::data
              aeroasis::analysis aeroasis::uplink
  PRIVATE_DEPS aeroasis::perception aeroasis::report fmt::fmt spdlog::spdlog Threads::Threads)
