# Self-contained HTML reports (inline SVG figures, embedded rasters): maps, Gantt charts, plots.
aeroasis_module(report
  PUBLIC_DEPS aeroasis::core
  PRIVATE_DEPS ${OpenCV_LIBS} fmt::fmt)
