#pragma once
// GeoTIFF exports of the mosaic (orthophoto) and the terrain's elevation grid (DEM), for GIS tools
// (QGIS, GDAL). GDAL stays out of this header (linked privately).
//
// Both are in one projected CRS: the orthographic projection centred at the mission frame's
// origin, on the frame's body's ellipsoid (EPSG method 9840; WGS 84 on Earth). Its x, y are the
// east, north of the ENU tangent plane the mosaic and the grid are built in (to a few centimetres
// over kilometres: the origin's altitude times the angle across the map), so the GeoTIFF's
// geotransform is the products' own ENU one (mosaic.json's geotransform_enu_m), with nothing
// resampled.
#include <string>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/mosaic.hpp"
#include "aeroasis/perception/terrain_reconstruction.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

// The DEM's value where the grid has no elevation (too few points in the cell).
inline constexpr float kDemNoDataM = -9999.0f;

// The products' CRS (above) as WKT.
std::string LocalTangentPlaneWkt(const LocalFrame& frame);

// Writes the mosaic as a 4-band 8-bit RGBA GeoTIFF (alpha 0 where no frame reaches; tiled,
// DEFLATE), from the BGRA overview MosaicBuilder::Overview gives, with its georeference.
// Written whole or not at all (temporary file, fsync, rename). Errors name the file and GDAL's
// message.
Status WriteOrthophotoGeoTiff(const std::string& path, const LocalFrame& frame, const Image& bgra,
                              const MosaicGeoreference& georeference);

// Writes the elevation grid as a 1-band float32 GeoTIFF: the altitude of each filled cell (the
// grid's ENU up converted to the recording's altitude datum at the cell, as GeoPoint::alt_m),
// kDemNoDataM where the grid has none. Written whole or not at all; errors name the file.
Status WriteElevationGeoTiff(const std::string& path, const LocalFrame& frame,
                             const ElevationGrid& grid);

}  // namespace aeroasis
