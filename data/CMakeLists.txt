find_package(ZLIB REQUIRED)  # crc32 of the payloads
aeroasis_module(data
  PUBLIC_DEPS aeroasis::core
  PRIVATE_DEPS SQLite::SQLite3 ZLIB::ZLIB fmt::fmt nlohmann_json::nlohmann_json)
