#include "aeroasis/perception/geotiff.hpp"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <cpl_vsi.h>
#include <fmt/format.h>
#include <gdal_frmts.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <array>
#include <atomic>
#include <cassert>
#include <cmath>
#include <memory>
#include <mutex>
#include <vector>

#include "aeroasis/core/atomic_file.hpp"

namespace aeroasis {
namespace {

GDALDriver* GeoTiffDriver() {
  static std::once_flag registered;
  // Only the GTiff driver: GDALAllRegister would load every driver and plugin for one format.
  std::call_once(registered, [] { GDALRegister_GTiff(); });
  return GetGDALDriverManager()->GetDriverByName("GTiff");
}

// GDAL's errors are collected for the message instead of printed, for the scope of one write.
class QuietGdalErrors {
 public:
  QuietGdalErrors() {
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
  }
  ~QuietGdalErrors() { CPLPopErrorHandler(); }
  QuietGdalErrors(const QuietGdalErrors&) = delete;
  QuietGdalErrors& operator=(const QuietGdalErrors&) = delete;
  static std::string Last() {
    const char* message = CPLGetLastErrorMsg();
    return message != nullptr && *message != '\0' ? message : "GDAL reported no reason";
  }
};

OGRSpatialReference LocalTangentPlane(const LocalFrame& frame) {
  OGRSpatialReference srs;
  const Ellipsoid& body = frame.body();
  const Ellipsoid wgs84 = Ellipsoid::Wgs84();
  if (body.equatorial_radius_m == wgs84.equatorial_radius_m &&
      body.flattening == wgs84.flattening) {
    srs.SetWellKnownGeogCS("WGS84");
  } else {
    // GDAL's inverse flattening 0 is a sphere.
    const double inverse_flattening = body.flattening > 0 ? 1.0 / body.flattening : 0.0;
    srs.SetGeogCS("aeroasis body", "aeroasis body datum", "aeroasis body ellipsoid",
                  body.equatorial_radius_m, inverse_flattening);
  }
  srs.SetProjCS(fmt::format("aeroasis local tangent plane at {:.9f} {:.9f}", frame.origin().lat_deg,
                            frame.origin().lon_deg)
                    .c_str());
  srs.SetOrthographic(frame.origin().lat_deg, frame.origin().lon_deg, 0.0, 0.0);
  srs.SetLinearUnits(SRS_UL_METER, 1.0);
  return srs;
}

struct DatasetCloser {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using Dataset = std::unique_ptr<GDALDataset, DatasetCloser>;

// GDAL writes the file in memory (/vsimem), which is then written atomically: a reader never sees
// a GeoTIFF GDAL is still writing.
std::string MemoryPath() {
  static std::atomic<unsigned long long> counter{0};
  return fmt::format("/vsimem/aeroasis_geotiff_{}.tif", counter++);
}

// Creates the dataset, lets `fill` write its bands, closes it and writes the bytes to `path`.
template <typename Fill>
Status WriteGeoTiff(const std::string& path, const LocalFrame& frame, int width, int height,
                    int bands, GDALDataType type, const std::array<double, 6>& geotransform,
                    const std::vector<std::pair<const char*, const char*>>& options, Fill fill) {
  assert(width > 0 && height > 0);
  QuietGdalErrors quiet;
  GDALDriver* driver = GeoTiffDriver();
  if (driver == nullptr) return Fail(fmt::format("{}: GDAL has no GTiff driver", path));
  char** creation = nullptr;
  for (const auto& [key, value] : options) creation = CSLSetNameValue(creation, key, value);
  const std::string memory = MemoryPath();
  Dataset dataset(driver->Create(memory.c_str(), width, height, bands, type, creation));
  CSLDestroy(creation);
  if (!dataset) return Fail(fmt::format("{}: cannot create the GeoTIFF: {}", path, quiet.Last()));
  std::array<double, 6> gt = geotransform;
  const OGRSpatialReference srs = LocalTangentPlane(frame);
  bool ok = dataset->SetGeoTransform(gt.data()) == CE_None &&
            dataset->SetSpatialRef(&srs) == CE_None && fill(*dataset);
  dataset.reset();  // GDAL writes the file on close
  ok = ok && CPLGetLastErrorType() < CE_Failure;
  vsi_l_offset size = 0;
  GByte* bytes = VSIGetMemFileBuffer(memory.c_str(), &size, TRUE);  // takes the buffer
  if (!ok || bytes == nullptr) {
    CPLFree(bytes);
    VSIUnlink(memory.c_str());
    return Fail(fmt::format("{}: cannot write the GeoTIFF: {}", path, quiet.Last()));
  }
  Status written = WriteFileAtomically(path, bytes, static_cast<std::size_t>(size));
  CPLFree(bytes);
  return written;
}

}  // namespace

std::string LocalTangentPlaneWkt(const LocalFrame& frame) {
  char* wkt = nullptr;
  LocalTangentPlane(frame).exportToWkt(&wkt);
  std::string text = wkt != nullptr ? wkt : "";
  CPLFree(wkt);
  return text;
}

Status WriteOrthophotoGeoTiff(const std::string& path, const LocalFrame& frame, const Image& bgra,
                              const MosaicGeoreference& g) {
  if (bgra.width < 1 || bgra.height < 1 || bgra.channels != 4 ||
      bgra.pixels.size() != static_cast<std::size_t>(bgra.width) * bgra.height * 4) {
    return Fail(fmt::format("{}: expected a non-empty BGRA mosaic, got {}x{}x{}", path, bgra.width,
                            bgra.height, bgra.channels));
  }
  assert(g.width_px == bgra.width && g.height_px == bgra.height && g.metres_per_pixel > 0);
  const std::array<double, 6> geotransform = {g.west_m, g.metres_per_pixel, 0.0, g.north_m,
                                              0.0,      -g.metres_per_pixel};
  const std::vector<std::pair<const char*, const char*>> options = {
      {"TILED", "YES"},       {"COMPRESS", "DEFLATE"}, {"PREDICTOR", "2"},
      {"ZLEVEL", "3"},  // a few times faster than the default 6, a few per cent larger
      {"PHOTOMETRIC", "RGB"}, {"ALPHA", "YES"},  // unassociated (not premultiplied) alpha
  };
  return WriteGeoTiff(path, frame, bgra.width, bgra.height, 4, GDT_Byte, geotransform, options,
                      [&](GDALDataset& dataset) {
                        // The buffer is B, G, R, A per pixel: its components go to bands 3, 2,
                        // 1, 4.
                        std::array<int, 4> band_of_component = {3, 2, 1, 4};
                        // GDAL's API takes a mutable buffer; a write only reads it.
                        auto* pixels = const_cast<std::uint8_t*>(bgra.pixels.data());
                        return dataset.RasterIO(
                                   GF_Write, 0, 0, bgra.width, bgra.height, pixels, bgra.width,
                                   bgra.height, GDT_Byte, 4, band_of_component.data(), 4,
                                   static_cast<GSpacing>(bgra.width) * 4, 1, nullptr) == CE_None;
                      });
}

Status WriteElevationGeoTiff(const std::string& path, const LocalFrame& frame,
                             const ElevationGrid& grid) {
  if (grid.cols < 1 || grid.rows < 1 ||
      grid.elevation_m.size() != static_cast<std::size_t>(grid.cols) * grid.rows) {
    return Fail(fmt::format("{}: expected a non-empty elevation grid, got {}x{}", path, grid.cols,
                            grid.rows));
  }
  std::vector<float> altitude_m(grid.elevation_m.size(), kDemNoDataM);
  for (int row = 0; row < grid.rows; ++row) {
    for (int col = 0; col < grid.cols; ++col) {
      const std::size_t i = grid.Index(col, row);
      const float up = grid.elevation_m[i];
      if (!std::isfinite(up)) continue;
      const Eigen::Vector2d en = grid.CellCentre(col, row);
      altitude_m[i] = static_cast<float>(frame.ToGeo(Eigen::Vector3d(en.x(), en.y(), up)).alt_m);
    }
  }
  const std::array<double, 6> geotransform = {grid.west_m, grid.resolution_m, 0.0, grid.north_m,
                                              0.0,         -grid.resolution_m};
  return WriteGeoTiff(
      path, frame, grid.cols, grid.rows, 1, GDT_Float32, geotransform,
      {{"TILED", "YES"}, {"COMPRESS", "DEFLATE"}, {"PREDICTOR", "3"}}, [&](GDALDataset& dataset) {
        GDALRasterBand* band = dataset.GetRasterBand(1);
        return band->SetNoDataValue(kDemNoDataM) == CE_None &&
               band->RasterIO(GF_Write, 0, 0, grid.cols, grid.rows, altitude_m.data(), grid.cols,
                              grid.rows, GDT_Float32, 0, 0, nullptr) == CE_None;
      });
}

}  // namespace aeroasis
