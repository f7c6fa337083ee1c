# The normal case among rocks and along a shore: the boats collide with them (Pymunk shapes), and they block
# the tracker's sensors along the line of sight (a blocked range reads "out of range"). The kinematic model
# knows none of it: what it costs is a sim-to-real gap of its own.
name: obstacles
extends: normal

world:
  physics:
    obstacles:
      rocks:                  # every episode starts with the tracker near the origin, the target 500-1500 away
        - {x: 900.0, y: 500.0, radius: 220.0}
        - {x: -700.0, y: -800.0, radius: 260.0}
        - {x: -1000.0, y: 700.0, radius: 200.0}
        - {x: 400.0, y: -1300.0, radius: 240.0}
      shores:
        - {start: [-6000.0, 2800.0], end: [6000.0, 2800.0], radius: 200.0}
      agent_radius: 20.0
      friction: 0.5
