# a world no scenario, test or earlier figure uses: a lighter, weaker-ruddered tracker, a current, two rocks
extends: normal
name: rocks
world:
  physics:
    boat:
      tracker: {mass: 1.7, moment: 1.9, rudder_gain: 0.024, max_thrust: 520.0}
    effects:
      current: {velocity: [15.0, 28.0]}
    obstacles:
      rocks:
        - {x: -600.0, y: 700.0, radius: 180.0}
        - {x: 1100.0, y: -300.0, radius: 240.0}
