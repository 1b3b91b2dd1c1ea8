// The GeoTIFF exports (perception/geotiff.hpp), read back with GDAL as a GIS would: size, bands,
// the geotransform, the CRS (an orthographic projection at the mission origin, whose x/y are the
// ENU east/north) and the pixels.
#include "aeroasis/perception/geotiff.hpp"

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>

#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

class GeoTiffTest : public ::testing::Test {
 protected:
  void SetUp() override { GDALAllRegister(); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  testing::UniqueTempDir temp_{"geotiff"};
  fs::path dir_ = temp_.path();
};

struct DatasetCloser {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using Dataset = std::unique_ptr<GDALDataset, DatasetCloser>;

Dataset Open(const std::string& path) {
  return Dataset(static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly)));
}

// Where GDAL puts a point of the file's CRS in latitude and longitude (degrees).
Eigen::Vector2d LatLonOf(const GDALDataset& dataset, double x, double y) {
  OGRSpatialReference source(*dataset.GetSpatialRef());
  source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRSpatialReference> geographic(source.CloneGeogCS());
  geographic->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRCoordinateTransformation> to_lat_lon(
      OGRCreateCoordinateTransformation(&source, geographic.get()));
  EXPECT_TRUE(to_lat_lon);
  if (!to_lat_lon || !to_lat_lon->Transform(1, &x, &y)) {
    return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  return {y, x};
}

// A BGRA mosaic whose left half is covered (B 10, G 20, R 30 + column) and right half empty.
Image TestMosaic(int width, int height) {
  Image image;
  image.width = width;
  image.height = height;
  image.channels = 4;
  image.pixels.assign(static_cast<std::size_t>(width) * height * 4, 0);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width / 2; ++col) {
      std::uint8_t* p = &image.pixels[(static_cast<std::size_t>(row) * width + col) * 4];
      p[0] = 10;
      p[1] = 20;
      p[2] = static_cast<std::uint8_t>(30 + col);
      p[3] = 255;
    }
  }
  return image;
}

const GeoPoint kSenecaOrigin{41.0360976, -83.30652, 286.02};

TEST_F(GeoTiffTest, OrthophotoReadsBackAsRgbaWithTheMosaicsGeotransformAndProjection) {
  const LocalFrame frame(kSenecaOrigin);
  const MosaicGeoreference g{-612.5, 880.25, 0.25, 40, 30};
  ASSERT_TRUE(WriteOrthophotoGeoTiff(Path("mosaic.tif"), frame, TestMosaic(40, 30), g));
  const Dataset d = Open(Path("mosaic.tif"));
  ASSERT_TRUE(d);
  ASSERT_EQ(d->GetRasterXSize(), 40);
  ASSERT_EQ(d->GetRasterYSize(), 30);
  ASSERT_EQ(d->GetRasterCount(), 4);
  double gt[6];
  ASSERT_EQ(d->GetGeoTransform(gt), CE_None);
  const double expected[6] = {-612.5, 0.25, 0, 880.25, 0, -0.25};
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(gt[i], expected[i]) << i;
  const GDALColorInterp interpretation[4] = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand,
                                             GCI_AlphaBand};
  for (int b = 0; b < 4; ++b) {
    EXPECT_EQ(d->GetRasterBand(b + 1)->GetColorInterpretation(), interpretation[b]) << b;
    EXPECT_EQ(d->GetRasterBand(b + 1)->GetRasterDataType(), GDT_Byte) << b;
  }
  // Pixel (3, 7) is covered: R 33, G 20, B 10, opaque; pixel (30, 7) is not: alpha 0.
  std::uint8_t rgba[4];
  for (int b = 0; b < 4; ++b) {
    ASSERT_EQ(d->GetRasterBand(b + 1)->RasterIO(GF_Read, 3, 7, 1, 1, &rgba[b], 1, 1, GDT_Byte, 0, 0,
                                                nullptr),
              CE_None);
  }
  EXPECT_EQ(rgba[0], 33);
  EXPECT_EQ(rgba[1], 20);
  EXPECT_EQ(rgba[2], 10);
  EXPECT_EQ(rgba[3], 255);
  std::uint8_t alpha = 1;
  ASSERT_EQ(
      d->GetRasterBand(4)->RasterIO(GF_Read, 30, 7, 1, 1, &alpha, 1, 1, GDT_Byte, 0, 0, nullptr),
      CE_None);
  EXPECT_EQ(alpha, 0);

  // The CRS: orthographic at the origin on WGS 84, in metres.
  const OGRSpatialReference* srs = d->GetSpatialRef();
  ASSERT_TRUE(srs);
  EXPECT_TRUE(srs->IsProjected());
  EXPECT_STREQ(srs->GetAttrValue("PROJECTION"), SRS_PT_ORTHOGRAPHIC);
  EXPECT_NEAR(srs->GetProjParm(SRS_PP_LATITUDE_OF_ORIGIN), kSenecaOrigin.lat_deg, 1e-12);
  EXPECT_NEAR(srs->GetProjParm(SRS_PP_CENTRAL_MERIDIAN), kSenecaOrigin.lon_deg, 1e-12);
  EXPECT_NEAR(srs->GetSemiMajor(), 6378137.0, 1e-6);
  EXPECT_NEAR(srs->GetInvFlattening(), 298.257223563, 1e-6);
  EXPECT_DOUBLE_EQ(srs->GetLinearUnits(), 1.0);
  // Each outer corner, and a point 2.5 km out, lands where the mission frame puts that
  // east/north (mosaic.json's corners) to within the origin's altitude times the angle between
  // the verticals (286 m x 1 km / 6371 km = 4.5 cm a km), plus a centimetre.
  for (const auto& [east, north] : {std::pair<double, double>{-612.5, 880.25},
                                    {-612.5 + 40 * 0.25, 880.25 - 30 * 0.25},
                                    {2000.0, -1500.0}}) {
    const GeoPoint expected_geo = frame.ToGeo(Eigen::Vector3d(east, north, 0));
    const Eigen::Vector2d lat_lon = LatLonOf(*d, east, north);
    const Eigen::Vector3d back =
        frame.ToEnu(GeoPoint{lat_lon.x(), lat_lon.y(), expected_geo.alt_m});
    const double tolerance_m = 0.01 + kSenecaOrigin.alt_m * std::hypot(east, north) / 6371e3;
    EXPECT_NEAR(back.x(), east, tolerance_m) << east << ", " << north;
    EXPECT_NEAR(back.y(), north, tolerance_m) << east << ", " << north;
  }
}

TEST_F(GeoTiffTest, DemReadsBackAsFloatAltitudesWithNodataWhereTheGridHasNone) {
  const LocalFrame frame(kSenecaOrigin);
  ElevationGrid grid;
  grid.west_m = 15.0;
  grid.north_m = 90.5;
  grid.resolution_m = 5.0;
  grid.cols = 3;
  grid.rows = 2;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  grid.elevation_m = {-75.5f, -70.25f, nan, -60.0f, nan, -52.75f};
  ASSERT_TRUE(WriteElevationGeoTiff(Path("dem.tif"), frame, grid));
  const Dataset d = Open(Path("dem.tif"));
  ASSERT_TRUE(d);
  ASSERT_EQ(d->GetRasterXSize(), 3);
  ASSERT_EQ(d->GetRasterYSize(), 2);
  ASSERT_EQ(d->GetRasterCount(), 1);
  double gt[6];
  ASSERT_EQ(d->GetGeoTransform(gt), CE_None);
  const double expected_gt[6] = {15.0, 5.0, 0, 90.5, 0, -5.0};
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(gt[i], expected_gt[i]) << i;
  GDALRasterBand* band = d->GetRasterBand(1);
  EXPECT_EQ(band->GetRasterDataType(), GDT_Float32);
  int has_nodata = 0;
  EXPECT_EQ(band->GetNoDataValue(&has_nodata), kDemNoDataM);
  EXPECT_TRUE(has_nodata);
  float values[6];
  ASSERT_EQ(band->RasterIO(GF_Read, 0, 0, 3, 2, values, 3, 2, GDT_Float32, 0, 0, nullptr), CE_None);
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 3; ++col) {
      const std::size_t i = grid.Index(col, row);
      if (std::isnan(grid.elevation_m[i])) {
        EXPECT_EQ(values[i], kDemNoDataM) << i;
        continue;
      }
      // The altitude of the cell: about the origin's 286 m plus its ENU up, less the curvature
      // (centimetres here).
      EXPECT_NEAR(values[i], kSenecaOrigin.alt_m + grid.elevation_m[i], 0.01) << i;
    }
  }
  EXPECT_STREQ(d->GetSpatialRef()->GetAttrValue("PROJECTION"), SRS_PT_ORTHOGRAPHIC);
}

// A simulated Titan flight's products are on Titan's sphere, not WGS 84.
TEST_F(GeoTiffTest, ATitanMissionsProductsAreOnTitansSphere) {
  const LocalFrame frame(GeoPoint{-10.2, 192.3 - 360, 6000}, Ellipsoid::Titan());
  ASSERT_TRUE(WriteOrthophotoGeoTiff(Path("mosaic.tif"), frame, TestMosaic(8, 6),
                                     MosaicGeoreference{-400, 300, 100, 8, 6}));
  const Dataset d = Open(Path("mosaic.tif"));
  ASSERT_TRUE(d);
  const OGRSpatialReference* srs = d->GetSpatialRef();
  ASSERT_TRUE(srs);
  EXPECT_NEAR(srs->GetSemiMajor(), Ellipsoid::Titan().equatorial_radius_m, 1e-6);
  EXPECT_NEAR(srs->GetSemiMinor(), Ellipsoid::Titan().equatorial_radius_m, 1e-6);
  const Eigen::Vector2d lat_lon = LatLonOf(*d, -400, 300);
  const Eigen::Vector3d back = frame.ToEnu(GeoPoint{lat_lon.x(), lat_lon.y(), 0});
  // 6 km of origin altitude times 500 m / 2575 km: about a metre.
  EXPECT_NEAR(back.x(), -400, 1.5);
  EXPECT_NEAR(back.y(), 300, 1.5);
}

TEST_F(GeoTiffTest, AFolderThatCannotBeWrittenIsAnErrorNamingTheFileAndLeavesNothing) {
  const LocalFrame frame(kSenecaOrigin);
  const std::string path = Path("missing/mosaic.tif");
  const Status s =
      WriteOrthophotoGeoTiff(path, frame, TestMosaic(8, 6), MosaicGeoreference{0, 0, 1, 8, 6});
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find(path), std::string::npos) << s.error().message;
  EXPECT_FALSE(fs::exists(path));
  Image empty;
  const Status e = WriteOrthophotoGeoTiff(Path("empty.tif"), frame, empty, MosaicGeoreference{});
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("empty.tif"), std::string::npos) << e.error().message;
  EXPECT_FALSE(fs::exists(Path("empty.tif")));
}

}  // namespace
}  // namespace aeroasis
