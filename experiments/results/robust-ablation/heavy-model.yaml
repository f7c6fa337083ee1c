# the calibration of anytime learn (30 physics episodes, seed 0) on heavy, fixed for every arm: pass it with --model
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
residual:
  tracker:
    dx: null
    dy: null
    heading:
      const: 0.0
      v: 0.0
      v_turn: 0.0
      v_turn_prev: 0.15867452200188314
      v_turn_abs_turn: 0.0
    speed:
      const: 0.0
      v: 0.0
      v_v: -6.821155820744382e-05
      v_cmd: 0.0
      v_cmd_prev: 0.0
  target:
    dx:
      const: 0.0
      vel: 0.0
      vel_v: 0.0
      lat: -0.48250939513870683
      cmd: 0.0
      cmd_prev: 0.0
    dy:
      const: 0.0
      vel: 0.0
      vel_v: 0.0
      lat: -0.5831260502843488
      cmd: 0.0
      cmd_prev: 0.0
    heading: null
    speed: null
  range_reading: 0.0
