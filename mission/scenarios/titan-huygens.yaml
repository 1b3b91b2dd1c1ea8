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
# `aeroasis fly`: more ground goals than fit in four hours at 1.5 m/s (the planner chooses), and
# no ground goal at the lake, the drainage system or the dunes: onboard analysis must find those
# in the survey imagery and request them itself.
goals:
  - {id: ground-plains-ne, lat_deg: -10.2055, lon_deg: 167.7357, priority: 6, tolerance_m: 400, storage_mb: 4}
  - {id: ground-plains-s, lat_deg: -10.4058, lon_deg: 167.6678, priority: 5, tolerance_m: 400, storage_mb: 4}
  - {id: ground-flow-sw, lat_deg: -10.3390, lon_deg: 167.4643, priority: 8, tolerance_m: 400, storage_mb: 4}
  - {id: ground-crater-nw, lat_deg: -10.1165, lon_deg: 167.4191, priority: 7, tolerance_m: 400, storage_mb: 4}
  - {id: ground-plains-se, lat_deg: -10.4503, lon_deg: 167.8035, priority: 4, tolerance_m: 400, storage_mb: 4}
  - {id: ground-plains-n, lat_deg: -10.0498, lon_deg: 167.6000, priority: 3, tolerance_m: 400, storage_mb: 4}
  - {id: ground-plains-ssw, lat_deg: -10.4725, lon_deg: 167.5548, priority: 5, tolerance_m: 400, storage_mb: 4}
  - {id: ground-plains-far-ne, lat_deg: -10.0720, lon_deg: 167.8261, priority: 6, tolerance_m: 400, storage_mb: 4}
mission:
  return_home: false
  energy_reserve_fraction: 0.2
  planner_interval_s: 60
  max_onboard_requests: 8
  survey_descent_m: 1000   # surveys fly at 5 km: 17 minutes down and 17 up at 1 m/s
  science_interval_s: 300
  signatures: titan-units
  downlink:
    - {start_s: 5000, end_s: 5600, rate_kbps: 32}
    - {start_s: 12000, end_s: 12600, rate_kbps: 32}
