aeroasis_module(planning
  PUBLIC_DEPS aeroasis::exec
  PRIVATE_DEPS fmt::fmt)
