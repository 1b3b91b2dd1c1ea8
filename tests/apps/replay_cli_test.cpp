// `aeroasis replay` as a user runs it on a folder of their own: the camera intrinsics come from
// the flight itself (camera.yaml, else --fx-px, else EXIF: recorded_flight.hpp's
// IntrinsicsSource), a folder none of them covers is refused naming what is missing; and a whole
// real flight replays end to end into products a GIS opens (mosaic.tif, dem.tif, read back with
// GDAL against mosaic.json and terrain.json).
#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "aeroasis/vehicle/image_io.hpp"
#include "common/run_cli.hpp"
#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

using testing::RunCli;

class ReplayCliTest : public ::testing::Test {
 protected:
  // The first `frames` frames of a shared flight, copied with their poses.csv rows (and nothing
  // else: no camera.yaml).
  fs::path CopyOfFlight(const std::string& name, int frames) {
    const fs::path from = testing::SharedDataPath("aerial/" + name);
    const fs::path to = dir_ / name;
    fs::create_directories(to);
    std::ifstream in(from / "poses.csv");
    std::ofstream out(to / "poses.csv");
    std::string line;
    std::getline(in, line);
    out << line << "\n";
    for (int i = 0; i < frames && std::getline(in, line); ++i) {
      out << line << "\n";
      fs::copy_file(from / line.substr(0, line.find(',')), to / line.substr(0, line.find(',')));
    }
    return to;
  }

  // Three plain 64x48 JPEGs (no EXIF at all) with their poses.csv rows.
  fs::path FlightWithoutExif() {
    const fs::path to = dir_ / "plain";
    fs::create_directories(to);
    Image image;
    image.width = 64;
    image.height = 48;
    image.channels = 3;
    image.pixels.assign(64 * 48 * 3, 0);
    for (std::size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = (i * 7919) % 251;
    std::ofstream poses(to / "poses.csv");
    poses << "filename,lat,lon,alt,timestamp,yaw\n";
    for (int i = 0; i < 3; ++i) {
      const std::string name = "f" + std::to_string(i) + ".jpg";
      EXPECT_TRUE(WriteImageFile(image, (to / name).string()));
      poses << name << ",46.1," << -91.9 + 1e-4 * i << ",250,2020-01-01T00:00:0" << 2 * i
            << "Z,90\n";
    }
    return to;
  }

  static nlohmann::json ReadJson(const fs::path& path) {
    std::ifstream in(path);
    return nlohmann::json::parse(in, nullptr, false);
  }

  testing::UniqueTempDir temp_{"replay_cli"};
  fs::path dir_ = temp_.path();
};

TEST_F(ReplayCliTest, ACopyOfASenecaFolderReplaysWithNoFlagsAndItsFocalLengthFromExif) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  const fs::path flight = CopyOfFlight("seneca_a", 4);
  const fs::path out = dir_ / "out";
  const auto r = RunCli("replay " + flight.string() + " --quiet --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The log says which source and what it gave.
  EXPECT_NE(r.output.find("camera intrinsics from camera crop factor: EXIF FocalLength 4.3 mm x "
                          "crop factor 5.58 of 'Canon' 'Canon PowerShot ELPH 300 HS'"),
            std::string::npos)
      << r.output;
  const nlohmann::json summary = ReadJson(out / "summary.json");
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary["intrinsics"]["source"], "camera crop factor");
  // The README's figure, 694 px at 1000 px (4.3 mm over a 6.20 mm wide sensor).
  EXPECT_NEAR(summary["intrinsics"]["fx_px"].get<double>(), 694, 0.02 * 694);
  EXPECT_EQ(summary["frames_processed"], 4);
}

// The same frames with their EXIF gone (decoded and written again): the last resort, the focal
// length from the first frames' motion against the GPS and the altimeter, lets them replay.
TEST_F(ReplayCliTest, ASenecaCopyWithoutExifReplaysWithASelfCalibratedFocalLength) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/seneca_a");
  const fs::path flight = CopyOfFlight("seneca_a", 12);
  for (const auto& entry : fs::directory_iterator(flight)) {
    if (entry.path().extension() != ".jpg") continue;
    auto image = ReadImageFile(entry.path().string());
    ASSERT_TRUE(image) << image.error().message;
    ASSERT_TRUE(WriteImageFile(*image, entry.path().string(), 90));
  }
  const fs::path out = dir_ / "out";
  const auto r = RunCli("replay " + flight.string() + " --quiet --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("camera intrinsics from self-calibration: self-calibration from the "
                          "first 12 frames"),
            std::string::npos)
      << r.output;
  const nlohmann::json summary = ReadJson(out / "summary.json");
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary["intrinsics"]["source"], "self-calibration");
  EXPECT_EQ(summary["frames_processed"], 12);
}

TEST_F(ReplayCliTest, AFolderWithNoIntrinsicsIsRefusedNamingWhatIsMissing) {
  const fs::path flight = FlightWithoutExif();
  const auto r = RunCli("replay " + flight.string() + " --quiet --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  for (const char* missing :
       {"no camera intrinsics", "f0.jpg: no camera.yaml", "no focal length given",
        "no EXIF FocalLengthIn35mmFilm", "no EXIF FocalLength",
        "no focal self-calibration from the first 3 frames: no height above ground",
        "pass --fx-px"}) {
    EXPECT_NE(r.output.find(missing), std::string::npos) << missing << " in:\n" << r.output;
  }
  // With a focal length every frame is navigated, the size from the images themselves (noise
  // makes no mosaic, which fails the run with exit 1 after the navigation).
  const auto given = RunCli("replay " + flight.string() + " --fx-px 60 --quiet --out " +
                            (dir_ / "given").string());
  EXPECT_NE(given.output.find("3 of 3 frames processed"), std::string::npos) << given.output;
  EXPECT_NE(given.output.find("camera intrinsics from given focal length: focal length given: fx "
                              "60.0 px at 64x48"),
            std::string::npos)
      << given.output;
}

TEST_F(ReplayCliTest, FxPxBesideACameraYamlIsRefusedSinceTheYamlComesFirst) {
  const fs::path flight = FlightWithoutExif();
  std::ofstream(flight / "camera.yaml")
      << "width_px: 64\nheight_px: 48\nfx_px: 50\nfy_px: 50\ncx_px: 31.5\ncy_px: 23.5\n";
  const auto r =
      RunCli("replay " + flight.string() + " --fx-px 60 --quiet --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--fx-px: " + flight.string() +
                          " has camera.yaml, which comes first; remove one of them"),
            std::string::npos)
      << r.output;
}

struct DatasetCloser {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using Dataset = std::unique_ptr<GDALDataset, DatasetCloser>;

// Caliterra's GPS contradicts its images after frame 7 (perception/README.md), so it is not held
// to the GPS-denied error target; it is the flight with no altimeter, and must replay end to end
// with no flags into the products a GIS opens.
TEST_F(ReplayCliTest, CaliterraReplaysEndToEndGpsDeniedIntoGeoTiffsThatMatchMosaicJson) {
  AEROASIS_REQUIRE_SHARED_DATA("aerial/caliterra");
  const fs::path out = dir_ / "caliterra";
  const auto r = RunCli("replay " + testing::SharedDataPath("aerial/caliterra") +
                        " --gps-denied --quiet --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json summary = ReadJson(out / "summary.json");
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary["frames_processed"], 36);  // every frame estimated
  EXPECT_EQ(summary["frames_skipped"], 0);
  EXPECT_EQ(summary["intrinsics"]["source"], "camera crop factor");
  EXPECT_FALSE(summary.contains("errors"));

  GDALAllRegister();
  const nlohmann::json mosaic = ReadJson(out / "mosaic.json");
  ASSERT_TRUE(mosaic.is_object());
  const Dataset tif(static_cast<GDALDataset*>(GDALOpen((out / "mosaic.tif").c_str(), GA_ReadOnly)));
  ASSERT_TRUE(tif) << "GDAL cannot open mosaic.tif";
  EXPECT_EQ(tif->GetRasterXSize(), mosaic["width_px"].get<int>());
  EXPECT_EQ(tif->GetRasterYSize(), mosaic["height_px"].get<int>());
  EXPECT_EQ(tif->GetRasterCount(), 4);
  EXPECT_EQ(tif->GetRasterBand(4)->GetColorInterpretation(), GCI_AlphaBand);
  double gt[6];
  ASSERT_EQ(tif->GetGeoTransform(gt), CE_None);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(gt[i], mosaic["geotransform_enu_m"][i].get<double>(), 1e-9) << i;
  }
  // The CRS: orthographic at mosaic.json's origin, on WGS 84.
  OGRSpatialReference srs(*tif->GetSpatialRef());
  EXPECT_STREQ(srs.GetAttrValue("PROJECTION"), SRS_PT_ORTHOGRAPHIC);
  EXPECT_NEAR(srs.GetProjParm(SRS_PP_LATITUDE_OF_ORIGIN), mosaic["origin"]["lat_deg"], 1e-9);
  EXPECT_NEAR(srs.GetProjParm(SRS_PP_CENTRAL_MERIDIAN), mosaic["origin"]["lon_deg"], 1e-9);
  EXPECT_NEAR(srs.GetSemiMajor(), mosaic["origin"]["equatorial_radius_m"], 1e-6);
  // Its outer corners, taken to latitude and longitude by GDAL, are mosaic.json's, to 1e-6 deg
  // (a tenth of a metre).
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRSpatialReference> geographic(srs.CloneGeogCS());
  geographic->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRCoordinateTransformation> to_lat_lon(
      OGRCreateCoordinateTransformation(&srs, geographic.get()));
  ASSERT_TRUE(to_lat_lon);
  const double w = tif->GetRasterXSize(), h = tif->GetRasterYSize();
  const std::pair<const char*, std::pair<double, double>> corners[] = {{"north_west", {0, 0}},
                                                                       {"north_east", {w, 0}},
                                                                       {"south_east", {w, h}},
                                                                       {"south_west", {0, h}}};
  for (const auto& [name, pixel] : corners) {
    double x = gt[0] + pixel.first * gt[1];
    double y = gt[3] + pixel.second * gt[5];
    ASSERT_TRUE(to_lat_lon->Transform(1, &x, &y)) << name;
    EXPECT_NEAR(y, mosaic["corners_lat_lon_deg"][name][0].get<double>(), 1e-6) << name;
    EXPECT_NEAR(x, mosaic["corners_lat_lon_deg"][name][1].get<double>(), 1e-6) << name;
  }

  // dem.tif: the terrain grid's geotransform, float32 with nodata, in the same CRS; a filled
  // cell holds the origin's altitude plus the grid's ENU up (no altimeter here: the climb's
  // start is 7-8 m above the ground, so the ground is some metres below the origin).
  const nlohmann::json terrain = ReadJson(out / "terrain.json");
  ASSERT_TRUE(terrain.is_object());
  const Dataset dem(static_cast<GDALDataset*>(GDALOpen((out / "dem.tif").c_str(), GA_ReadOnly)));
  ASSERT_TRUE(dem) << "GDAL cannot open dem.tif";
  const nlohmann::json& grid = terrain["grid"];
  EXPECT_EQ(dem->GetRasterXSize(), grid["cols"].get<int>());
  EXPECT_EQ(dem->GetRasterYSize(), grid["rows"].get<int>());
  double dem_gt[6];
  ASSERT_EQ(dem->GetGeoTransform(dem_gt), CE_None);
  EXPECT_NEAR(dem_gt[0], grid["west_m"].get<double>(), 1e-9);
  EXPECT_NEAR(dem_gt[1], grid["resolution_m"].get<double>(), 1e-9);
  EXPECT_NEAR(dem_gt[3], grid["north_m"].get<double>(), 1e-9);
  EXPECT_NEAR(dem_gt[5], -grid["resolution_m"].get<double>(), 1e-9);
  EXPECT_TRUE(OGRSpatialReference(*dem->GetSpatialRef()).IsSame(tif->GetSpatialRef()));
  GDALRasterBand* band = dem->GetRasterBand(1);
  EXPECT_EQ(band->GetRasterDataType(), GDT_Float32);
  int has_nodata = 0;
  const double nodata = band->GetNoDataValue(&has_nodata);
  EXPECT_TRUE(has_nodata);
  // The first filled cell of terrain_grid.csv (east_m,north_m,lat,lon,elevation_m,...).
  std::ifstream csv(out / "terrain_grid.csv");
  std::string line;
  std::getline(csv, line);
  ASSERT_TRUE(std::getline(csv, line));
  std::stringstream cells(line);
  double east = 0, north = 0, lat = 0, lon = 0, up = 0;
  char comma = 0;
  cells >> east >> comma >> north >> comma >> lat >> comma >> lon >> comma >> up;
  const int col = static_cast<int>(std::floor((east - dem_gt[0]) / dem_gt[1]));
  const int row = static_cast<int>(std::floor((north - dem_gt[3]) / dem_gt[5]));
  float altitude = 0;
  ASSERT_EQ(band->RasterIO(GF_Read, col, row, 1, 1, &altitude, 1, 1, GDT_Float32, 0, 0, nullptr),
            CE_None);
  EXPECT_NE(altitude, nodata);
  EXPECT_NEAR(altitude, mosaic["origin"]["alt_m"].get<double>() + up, 0.05) << line;
}

}  // namespace
}  // namespace aeroasis
