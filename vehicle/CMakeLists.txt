# libjpeg directly (besides OpenCV's use of it): its corrupt-data warnings tell a damaged frame.
find_package(JPEG REQUIRED)
aeroasis_module(vehicle
  PUBLIC_DEPS aeroasis::core
  PRIVATE_DEPS ${OpenCV_LIBS} JPEG::JPEG exiv2lib fmt::fmt)
