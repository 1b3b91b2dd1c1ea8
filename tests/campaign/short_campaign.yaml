# A five-minute mission for campaign tests (tests/campaign/slurm_cluster_test.sh, the campaign CLI
# tests): three goals in a gusty, shifting westerly, so the policies differ and seed 23 differs
# from seeds 21 and 22; small cameras and a small terrain keep a mission to about 2 s of CPU.
name: campaign-short
description: five minutes in a gusty westerly with three imaging goals, for campaign tests
vehicle: jpl-field-aerobot
seed: 21
duration_s: 300
nav_frame_interval_s: 5
origin: {lat_deg: 34.5975, lon_deg: -117.3830, alt_m: 850}
start: {alt_m: 1050, heading_deg: 90, airspeed_mps: 8}
terrain: {source: generated, style: mojave, seed: 3, extent_m: 3000, resolution_m: 4, base_elevation_m: 850}
wind: {mean_speed_mps: 6, from_direction_deg: 265, gust_stddev_mps: 2, gust_timescale_s: 25,
       shift_interval_s: 100, shift_stddev_deg: 40}
sensors: {gps_noise_m: 1.5, gps_dropout_rate_per_s: 0}
cameras:
  navigation: {width_px: 160, height_px: 120, hfov_deg: 50, channels: 1}
  science: {width_px: 200, height_px: 150, hfov_deg: 75}
goals:
  - {id: east, lat_deg: 34.5985, lon_deg: -117.3740, priority: 10, tolerance_m: 30}
  - {id: north, lat_deg: 34.6040, lon_deg: -117.3790, priority: 6, tolerance_m: 30}
  - {id: west, lat_deg: 34.5990, lon_deg: -117.3845, priority: 4, tolerance_m: 30}
mission:
  return_home: false
  energy_reserve_fraction: 0.15
  airspeed_mps: 10
  planner_interval_s: 10
