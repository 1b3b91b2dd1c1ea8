aeroasis_module(sim
  PUBLIC_DEPS aeroasis::vehicle aeroasis::core
  PRIVATE_DEPS ${OpenCV_LIBS} fmt::fmt)
# The renderer's vector kernels must round as its scalar code does (render_lanes.hpp): no fused
# multiply-adds, whatever the compiler's default or the target's instruction set.
set_source_files_properties(src/camera.cpp src/render_lanes.cpp PROPERTIES COMPILE_OPTIONS
                            -ffp-contract=off)
