goals:
  - id: crater-rim
    lat_deg: 34.61
    lon_deg: -117.39
    alt_m: 1500
    priority: 5
    tolerance_m: 40
    kind: image
    window_open_s: 0
    window_close_s: 1800
  - {id: dune-field, lat_deg: 34.59, lon_deg: -117.37, priority: 2, kind: survey, duration_s: 120,
     energy_wh: 3, storage_mb: 20, origin: onboard}
