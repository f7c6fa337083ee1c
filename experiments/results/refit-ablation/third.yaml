# a world no scenario, test or earlier figure uses: a middling hull, more thrust, a crosswise current
extends: normal
name: third
world:
  physics:
    boat:
      tracker: {mass: 2.2, moment: 2.6, rudder_gain: 0.03, max_thrust: 500.0, max_power: 180000.0}
    effects:
      current: {velocity: [-22.0, 31.0]}
