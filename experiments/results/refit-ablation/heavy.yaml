name: heavy
seed: 0
world:
  task:
    steps: 20
    tracking_distance: 1500
    sensor_range: 3000
    placement_min: 500
    placement_max: 1500
    detection_radius: 1000
    detection_p0: 1.0
    detection_floor: 0.0
    tracker_max_speed: 600
    flee_speed: 900
    target_change_p: 0.3
    target_max_turn_deg: 90
    full_payoff_fraction: 0.75
    sensors:
      range_rel_sd: 0.03
      speed_rel_sd: 0.03
      angle_sd_deg: 3.0
      sector_error_p: 0.05
  target:
    mean: 250.0
    sd: 33.3
  physics:
    vehicle: boat
    substeps: 8
    boat:
      tracker:
        mass: 4.0
        moment: 4.0
        max_thrust: 400.0
        max_power: 220000.0
        reverse: 0.5
        surge_linear: 0.2
        surge_quadratic: 0.0006
        sway_linear: 6.0
        sway_quadratic: 0.02
        yaw_linear: 4.0
        yaw_quadratic: 2.0
        rudder_gain: 0.02
        max_rudder_deg: 35.0
        speed_gain: 1.2
        heading_gain: 30.0
        rate_gain: 7.0
      target:
        mass: 1.0
        moment: 1.0
        max_thrust: 1600.0
        max_power: 600000.0
        reverse: 0.5
        surge_linear: 0.2
        surge_quadratic: 0.0004
        sway_linear: 6.0
        sway_quadratic: 0.02
        yaw_linear: 4.0
        yaw_quadratic: 2.0
        rudder_gain: 0.03
        max_rudder_deg: 35.0
        speed_gain: 2.5
        heading_gain: 30.0
        rate_gain: 7.0
    ideal:
      tracker:
        mass: 1.0
        moment: 1.0
        max_thrust: 700.0
        max_torque: 60.0
        speed_time_constant: 1.0
        max_turn_rate_deg: 45.0
      target:
        mass: 1.0
        moment: 1.0
        max_thrust: 1400.0
        max_torque: 60.0
        speed_time_constant: 0.5
        max_turn_rate_deg: 60.0
    effects: {}
    obstacles:
      rocks: []
      shores: []
      agent_radius: 20.0
      friction: 0.5
  model:
    substeps: 8
    extensions: {}
evaluation:
  episodes: 1000
  batch: 1000
learning:
  population: 50
  episodes: 20
  selection: sus
  elitism: 3
  baseline_rate: 0.0
  strength_conflict: true
  operators:
    clustering: false
    lamarckian: false
