# the calibration of anytime learn (30 physics episodes, seed 0) on normal.yaml, fixed for every arm: pass it with --model
extensions:
  current: null
  drag: null
  actuation_delay: null
  lateral_slip:
    slip: 0.0521
  sensor_bias: null
  speed_lag: null
  turn_rate_limit: null
  acceleration_limit:
    tracker: 359.1311
    tracker_power: 82854.4796
    tracker_brake: 239.5259
    target: 926.639
    target_power: 496487.2498
    target_brake: 123.4707
  turn_acceleration: null
  speed_turn_limit:
    tracker_deg: 21.2675
    target_deg: 14.6147
  lag_by_speed: null
substeps: 8
residual:
  tracker:
    dx: null
    dy: null
    heading: null
    speed: null
  target:
    dx:
      const: 0.0
      vel: 0.0
      vel_v: 0.0
      lat: -0.5271372781542843
      cmd: 0.0
      cmd_prev: 0.0
    dy:
      const: 0.0
      vel: 0.0
      vel_v: 0.0
      lat: -0.6022203163567074
      cmd: 0.0
      cmd_prev: 0.0
    heading: null
    speed: null
  range_reading: 0.0
