aeroasis_module(sim
  PUBLIC_DEPS aeroasis::vehicle aeroasis::core
  PRIVATE_DEPS ${OpenCV_LIBS} fmt::fmt)
