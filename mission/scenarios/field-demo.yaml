# The JPL aerobot field demonstration (Southern California Logistics Airport, Victorville, CA,
# November 2008): two ground imaging goals in strong wind. The leg to the first goal runs
# downwind and arrives early; the leg to the second runs into the wind and arrives late.
name: field-demo
description: JPL aerobot over the Mojave near Victorville in a strong westerly
vehicle: jpl-field-aerobot
seed: 7
start_utc: 2008-11-15T18:00:00Z
duration_s: 3600
nav_frame_interval_s: 3.0
origin: {lat_deg: 34.5975, lon_deg: -117.3830, alt_m: 850}
start: {alt_m: 1250, heading_deg: 90, airspeed_mps: 7}
terrain:
  source: generated
  style: mojave
  seed: 11
  extent_m: 5000
  resolution_m: 2.0
  base_elevation_m: 850
  relief_m: 25
wind:
  mean_speed_mps: 5.0
  from_direction_deg: 265
  gust_stddev_mps: 1.2
  gust_timescale_s: 25
  spatial_variation_mps: 1.0
  spatial_scale_m: 2500
  shift_interval_s: 600
  shift_stddev_deg: 15
sensors:
  gps_noise_m: 1.5
  gps_dropout_rate_per_s: 0.002
  gps_mean_dropout_s: 15
cameras:
  navigation: {width_px: 320, height_px: 240, hfov_deg: 50, channels: 1, noise_stddev: 2}
  science: {width_px: 1024, height_px: 768, hfov_deg: 75, channels: 3, noise_stddev: 2}
route:
  - {id: ground-goal-1, kind: image, lat_deg: 34.5990, lon_deg: -117.3650, tolerance_m: 30, airspeed_mps: 8}
  - {id: ground-goal-2, kind: image, lat_deg: 34.5935, lon_deg: -117.3935, tolerance_m: 30, airspeed_mps: 9}
  - {id: loiter-home, kind: station_keep, lat_deg: 34.5975, lon_deg: -117.3830, radius_m: 60, duration_s: 300}
# `aeroasis fly`: the ground's two imaging goals (a goal file's fields), flown by the planner.
goals:
  - {id: ground-goal-1, lat_deg: 34.5990, lon_deg: -117.3650, priority: 10, tolerance_m: 30, storage_mb: 3}
  - {id: ground-goal-2, lat_deg: 34.5935, lon_deg: -117.3935, priority: 10, tolerance_m: 30, storage_mb: 3}
mission:
  home: {lat_deg: 34.5910, lon_deg: -117.3935}   # the recovery site, south of goal 2
  home_tolerance_m: 60
  energy_reserve_fraction: 0.15
  land_on_reserve: true  # lands at the reserve rather than cross it (the recovery site, after the return)
  airspeed_mps: 10
  planner_interval_s: 10
  science_interval_s: 30
  science_start_s: 100   # survey imaging begins after the launch leg
  signatures: mojave-units
  downlink:
    - {start_s: 3000, end_s: 3600, rate_kbps: 256}
