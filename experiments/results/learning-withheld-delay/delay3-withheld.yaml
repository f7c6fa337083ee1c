# the same delay, withheld from the calibration's candidates: only the discovered residual can take it
extends: delay3-named.yaml
name: delay3-withheld
diagnosis:
  candidates: [speed_lag, turn_rate_limit, drag, current, lateral_slip, sensor_bias, acceleration_limit,
               turn_acceleration, speed_turn_limit, lag_by_speed]
