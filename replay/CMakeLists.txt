# `aeroasis replay` as a library: the onboard perception, and the onboard science a caller plugs
# in, over a recorded flight, with every product it writes.
aeroasis_module(replay
  PUBLIC_DEPS aeroasis::core aeroasis::vehicle aeroasis::perception aeroasis::analysis
              aeroasis::data aeroasis::report
  PRIVATE_DEPS fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json)
