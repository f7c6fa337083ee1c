# Unmodelled effects come and go in the physics world while the target's speed stays the normal case's.
# The speed monitor cannot see them; the model monitor (condition anytime_model) has to. Units: distance
# units and decision steps.
extends: table1
name: effects

anytime:
  episodes: 500
  conditions: [anytime, anytime_model, baseline]
  schedule:
    - {first: 1, last: 100, mean: 250.0, sd: 33.3}
    # the range sensor reads 350 short: a strategy tuned on true ranges holds off too far and loses the target
    - {first: 101, last: 250, mean: 250.0, sd: 33.3, effects: {sensor_bias: {range: -350.0}}}
    - {first: 251, last: 300, mean: 250.0, sd: 33.3}
    # the tracker's commands land two steps late: turns and approaches overshoot
    - {first: 301, last: 450, mean: 250.0, sd: 33.3, effects: {actuation_delay: {steps: 2}}}
    - {first: 451, last: 500, mean: 250.0, sd: 33.3}
