# effects.yaml with its two effects (the sensor's bias, the actuation delay) left out of the model monitor's
# candidates: the catalogue cannot name them, so the monitor has only its discovered residual to close the gap.
extends: effects
name: effects-withheld
monitor:
  model:
    candidates: [speed_lag, turn_rate_limit, drag, current, lateral_slip, acceleration_limit, turn_acceleration,
                 speed_turn_limit, lag_by_speed]
