# a fourth hull used by no scenario, test or earlier figure: heavy-ish, little keel, a weak engine, a current
extends: normal
name: fourth
world:
  physics:
    boat:
      tracker: {mass: 3.1, moment: 3.6, rudder_gain: 0.026, max_thrust: 330.0, max_power: 150000.0, sway_linear: 3.5}
    effects:
      current: {velocity: [17.0, -12.0]}
