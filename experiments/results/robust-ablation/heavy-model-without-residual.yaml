# heavy-model.yaml without its residual: the catalogue's part of the same calibration
extensions:
  current: null
  drag: null
  actuation_delay: null
  lateral_slip:
    slip: 0.1213
  sensor_bias: null
  speed_lag: null
  turn_rate_limit: null
  acceleration_limit:
    tracker: 76.2135
    tracker_power: 64911.5659
    tracker_brake: 65.511
    target: 9950.005
    target_power: 405487.7586
    target_brake: 161.6587
  turn_acceleration: null
  speed_turn_limit:
    tracker_deg: 7.5386
    target_deg: 16.4457
  lag_by_speed: null
substeps: 8
