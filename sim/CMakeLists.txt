# The scenario's scripted route is the executive's (exec/scripted_route.hpp).
aeroasis_module(sim
  PUBLIC_DEPS aeroasis::vehicle aeroasis::exec aeroasis::core
  PRIVATE_DEPS ${OpenCV_LIBS} fmt::fmt)
# The embedded scenarios: each scenarios/<name>.yaml becomes a string in the library, so
# `aeroasis sim --scenario field-demo` works from any directory.
include(${PROJECT_SOURCE_DIR}/core/embed_scenarios.cmake)
aeroasis_embed_texts(aeroasis_sim EmbeddedScenarioTexts scenarios/*.yaml)
