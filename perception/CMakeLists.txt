# Point clouds for terrain structure (PLY, outlier removal). PCL's VTK asks for MPI, whose CMake
# module needs the C compiler.
enable_language(C)
find_package(PCL 1.13 REQUIRED COMPONENTS common io filters)
aeroasis_module(perception
  PUBLIC_DEPS aeroasis::vehicle
  PRIVATE_DEPS ${OpenCV_LIBS} Ceres::ceres fmt::fmt nlohmann_json::nlohmann_json
               pcl_common pcl_io pcl_filters
               GDAL::GDAL)  # GeoTIFF exports (geotiff.hpp)
# The superpixels' vector kernels must round as ximgproc's scalar code does (superpixels.hpp): no
# fused multiply-adds, whatever the compiler's default or the target's instruction set.
set_source_files_properties(src/superpixels.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
