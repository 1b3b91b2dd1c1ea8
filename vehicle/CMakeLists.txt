aeroasis_module(vehicle
  PUBLIC_DEPS aeroasis::core
  PRIVATE_DEPS ${OpenCV_LIBS} exiv2lib fmt::fmt)
