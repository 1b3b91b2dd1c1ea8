aeroasis_module(perception
  PUBLIC_DEPS aeroasis::vehicle
  PRIVATE_DEPS ${OpenCV_LIBS} Ceres::ceres fmt::fmt)
