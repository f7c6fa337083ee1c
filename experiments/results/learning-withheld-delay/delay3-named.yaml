# a three-step actuation delay on the boat, which the calibration may name
extends: normal
name: delay3-named
world:
  physics:
    effects:
      actuation_delay: {steps: 3}
