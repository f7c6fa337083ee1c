# a current no scenario, test or table uses, which the calibration may name
extends: normal
name: current2-named
world:
  physics:
    effects:
      current: {velocity: [21.0, -27.0]}
