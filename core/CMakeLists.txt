aeroasis_module(core
  PUBLIC_DEPS Eigen3::Eigen tl::expected nlohmann_json::nlohmann_json
  PRIVATE_DEPS yaml-cpp ${GeographicLib_LIBRARIES} fmt::fmt)
target_include_directories(aeroasis_core PRIVATE ${GeographicLib_INCLUDE_DIRS})
