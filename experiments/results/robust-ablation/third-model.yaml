# the calibration of anytime learn (30 physics episodes, seed 0) on third, fixed for every arm: pass it with --model
extensions:
  current:
    velocity:
    - -23.5812
    - 29.4817
    shear: 0.0
    vortex_speed: 0.0
    vortex_radius: 1000.0
    vortex_center:
    - 0.0
    - 0.0
  drag: null
  actuation_delay: null
  lateral_slip:
    slip: 0.0847
  sensor_bias: null
  speed_lag:
    tracker: 1.3886
    target: 0.3323
  turn_rate_limit: null
  acceleration_limit: null
  turn_acceleration:
    tracker_deg: 144.032
    target_deg: 694.1248
  speed_turn_limit:
    tracker_deg: 15.8756
    target_deg: 15.7972
  lag_by_speed: null
substeps: 8
residual:
  tracker:
    dx: null
    dy: null
    heading: null
    speed: null
  target:
    dx: null
    dy: null
    heading: null
    speed: null
  range_reading: 0.0
