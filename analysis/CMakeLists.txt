aeroasis_module(analysis
  PUBLIC_DEPS aeroasis::perception aeroasis::data
  PRIVATE_DEPS fmt::fmt nlohmann_json::nlohmann_json)
include(${PROJECT_SOURCE_DIR}/core/embed_scenarios.cmake)  # signatures/*.yaml by name
aeroasis_embed_texts(aeroasis_analysis EmbeddedSignatureTexts signatures/*.yaml)
