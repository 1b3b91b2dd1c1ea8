# libjpeg directly (besides OpenCV's use of it): its corrupt-data warnings tell a damaged frame.
find_package(JPEG REQUIRED)
# lensfun's camera database (crop factors by EXIF Make/Model). Found by hand: its pkg-config file
# asks for glib's headers, which its C++ API does not include.
find_path(LENSFUN_INCLUDE_DIR lensfun.h PATH_SUFFIXES lensfun REQUIRED)
find_library(LENSFUN_LIBRARY lensfun REQUIRED)
# Its database (liblensfun-data-v1), loaded from this folder only: the same crop factors on every
# run (lensfun's own search adds the user's folders), and without the filename its search leaks.
find_path(LENSFUN_DATA_DIR compact-canon.xml PATH_SUFFIXES share/lensfun/version_1 REQUIRED)
aeroasis_module(vehicle
  PUBLIC_DEPS aeroasis::core
  PRIVATE_DEPS ${OpenCV_LIBS} JPEG::JPEG exiv2lib fmt::fmt ${LENSFUN_LIBRARY})
target_include_directories(aeroasis_vehicle SYSTEM PRIVATE ${LENSFUN_INCLUDE_DIR})
target_compile_definitions(aeroasis_vehicle PRIVATE AEROASIS_LENSFUN_DATA_DIR="${LENSFUN_DATA_DIR}")
# Crop factors of the cameras lensfun lacks (vehicle/cameras/*.xml, lensfun's format).
include(${PROJECT_SOURCE_DIR}/core/embed_scenarios.cmake)
aeroasis_embed_texts(aeroasis_vehicle EmbeddedCameraDatabaseTexts cameras/*.xml)
