# the same current, withheld from the calibration's candidates: only the discovered residual can take it
extends: current2-named.yaml
name: current2-withheld
diagnosis:
  candidates: [speed_lag, turn_rate_limit, drag, actuation_delay, lateral_slip, sensor_bias, acceleration_limit,
               turn_acceleration, speed_turn_limit, lag_by_speed]
