#pragma once
// What the simulator builds its world from: the terrain, the wind, the cameras and the sensors of a
// scenario (scenario.hpp reads them from its file). Plain data, validated at load.
#include <cmath>
#include <cstdint>
#include <string>

namespace aeroasis {

struct TerrainSpec {
  enum class Source { kGenerated, kOrthophoto };
  Source source = Source::kGenerated;
  // Generated worlds. "titan": methane lakes, dunes, channels, cryovolcanic flow, craters on
  // plains; "mojave": a desert of the same unit kinds with Earth colours (playa, washes, lava,
  // dunes).
  std::string style = "titan";
  std::uint64_t seed = 1;
  double extent_m = 4000.0;       // square map, centred on the scenario origin
  double resolution_m = 2.0;      // metres per cell
  double base_elevation_m = 0.0;  // ellipsoidal height of the plains
  double relief_m = 30.0;         // typical elevation range of the generated topography
  // Orthophoto worlds: an image whose pixel (0,0) is the north-west corner, north up.
  std::string orthophoto_path;
  double orthophoto_resolution_m = 1.0;
};

struct WindSpec {
  double mean_speed_mps = 0.0;
  double from_direction_deg = 0.0;     // meteorological: the direction the wind blows FROM
  double gust_stddev_mps = 0.0;        // stationary std-dev of the gust component
  double gust_timescale_s = 20.0;      // correlation time of gusts
  double spatial_variation_mps = 0.0;  // amplitude of the spatially varying component
  double spatial_scale_m = 2000.0;     // wavelength of the spatial variation
  double shift_interval_s = 0.0;       // mean time between direction shifts; 0: none
  double shift_stddev_deg = 0.0;       // size of a direction shift
  double shear_per_km = 0.0;           // fractional speed increase per km of altitude above base

  // The spread of the wind speed about the mean, along the wind: the gusts (per axis) and the
  // spatial component (its RMS over both axes), what a forecast says of the winds to expect.
  double SpeedStddevMps() const {
    return std::sqrt(gust_stddev_mps * gust_stddev_mps +
                     0.5 * spatial_variation_mps * spatial_variation_mps);
  }
};

struct CameraSpec {
  int width_px = 640;
  int height_px = 480;
  double hfov_deg = 60.0;
  int channels = 1;
  double noise_stddev = 2.0;  // pixel noise, grey levels
};

struct SensorSpec {
  double gps_noise_m = 2.0;
  double gps_dropout_rate_per_s = 0.0;  // rate at which GPS outages begin
  double gps_mean_dropout_s = 10.0;
  double compass_noise_deg = 1.0;
  double baro_noise_m = 1.0;
  double laser_noise_m = 0.2;
  double imu_gyro_noise_dps = 0.05;
  double imu_accel_noise_mps2 = 0.02;
  double anemometer_noise_mps = 0.2;
};

}  // namespace aeroasis
