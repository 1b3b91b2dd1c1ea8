# A Titan aerobot surveying the Huygens landing region at about 6 km, as in the AerOASIS concept:
# slow winds, a radioisotope power source plus battery, and a generated landscape with a methane
# lake, a drainage system and dunes for onboard analysis to find.
name: titan-huygens
description: Titan aerobot at 6 km over the Huygens landing region
vehicle: titan-aerobot
body: titan
seed: 2005
start_utc: 2005-01-14T12:00:00Z
duration_s: 14400
nav_frame_interval_s: 240
origin: {lat_deg: -10.25, lon_deg: 167.6, alt_m: 0}
start: {alt_m: 6000, heading_deg: 100, airspeed_mps: 1.5}
terrain:
  source: generated
  style: titan
  seed: 1655
  extent_m: 24000
  resolution_m: 12
  base_elevation_m: 0
  relief_m: 150
wind:
  mean_speed_mps: 0.6
  from_direction_deg: 250
  gust_stddev_mps: 0.15
  gust_timescale_s: 600
  spatial_variation_mps: 0.2
  spatial_scale_m: 15000
  shift_interval_s: 3600
  shift_stddev_deg: 20
sensors:
  gps_dropout_rate_per_s: 0   # no GPS at Titan: the navigation fix stands in for radio ranging
  gps_noise_m: 50
cameras:
  navigation: {width_px: 640, height_px: 480, hfov_deg: 50, channels: 1, noise_stddev: 2}
  science: {width_px: 1024, height_px: 768, hfov_deg: 75, channels: 3, noise_stddev: 2}
route:
  - {id: survey-east, kind: image, lat_deg: -10.22, lon_deg: 167.72, tolerance_m: 400, airspeed_mps: 2.0}
  - {id: survey-south, kind: image, lat_deg: -10.40, lon_deg: 167.66, tolerance_m: 400, airspeed_mps: 2.0}
  - {id: survey-west, kind: image, lat_deg: -10.32, lon_deg: 167.48, tolerance_m: 400, airspeed_mps: 2.0}
