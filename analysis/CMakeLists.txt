aeroasis_module(analysis
  PUBLIC_DEPS aeroasis::perception aeroasis::data
  PRIVATE_DEPS opencv_core opencv_imgproc fmt::fmt nlohmann_json::nlohmann_json spdlog::spdlog)
include(${PROJECT_SOURCE_DIR}/core/embed_scenarios.cmake)  # signatures/*.yaml by name
aeroasis_embed_texts(aeroasis_analysis EmbeddedSignatureTexts signatures/*.yaml)
# The learned tile models (analysis/models/*.txt, see tile_model.hpp) by name.
aeroasis_embed_texts(aeroasis_analysis EmbeddedTileModelTexts models/*.txt)
