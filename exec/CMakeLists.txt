aeroasis_module(exec
  PUBLIC_DEPS aeroasis::vehicle
  PRIVATE_DEPS fmt::fmt)
