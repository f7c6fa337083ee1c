name: heavy
seed: 0
world:
  task:
    steps: 20
    tracking_distance: 1500.0
    sensor_range: 3000.0
    placement_min: 500.0
    placement_max: 1500.0
    detection_radius: 1000.0
    detection_p0: 1.0
    detection_floor: 0.0
    tracker_max_speed: 600.0
    flee_speed: 900.0
    target_change_p: 0.3
    target_max_turn_deg: 90.0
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
    effects:
      current: null
      drag: null
      actuation_delay: null
      lateral_slip: null
      sensor_bias: null
    obstacles:
      rocks: []
      shores: []
      agent_radius: 20.0
      friction: 0.5
  model:
    extensions:
      current: null
      drag: null
      actuation_delay: null
      lateral_slip:
        slip: 0.0893
      sensor_bias: null
      speed_lag: null
      turn_rate_limit: null
      acceleration_limit:
        tracker: 90.1483
        tracker_power: 20621.2869
        tracker_brake: 74.7702
        target: 1074.3355
        target_power: 480746.1994
        target_brake: 182.4451
      turn_acceleration: null
      speed_turn_limit:
        tracker_deg: 8.221
        target_deg: 16.59
      lag_by_speed: null
    substeps: 8
    residual:
      tracker:
        dx:
          const: 0.0
          vel: 0.0
          vel_v: 0.0
          lat: -0.14232221130433073
          cmd: 0.0
          cmd_prev: 0.0
          swing: -0.16914964917258368
        dy:
          const: 0.0
          vel: 0.0
          vel_v: 0.0
          lat: -0.13997988672263417
          cmd: 0.0
          cmd_prev: 0.0
          swing: -0.16456070951690502
        heading:
          const: 0.0
          v: 0.0
          v_turn: -0.04207042442268594
          v_turn_prev: 0.1341559958060367
          v_turn_abs_turn: 0.0
        speed: null
        lag: 1
      target:
        dx:
          const: 0.0
          vel: 0.0
          vel_v: 0.0
          lat: -0.4666594784318307
          cmd: 0.0
          cmd_prev: 0.0
          swing: 0.0
        dy:
          const: 0.0
          vel: 0.0
          vel_v: 0.0
          lat: -0.48055663579575075
          cmd: 0.0
          cmd_prev: 0.0
          swing: 0.0
        heading: null
        speed: null
        lag: 1
      range_reading: 0.0
evaluation:
  episodes: 1000
  batch: 1000
learning:
  population: 50
  episodes: 20
  selection: sus
  rank_pressure: 1.6
  threshold_share: 0.25
  baseline_rate: 0.0
  elitism: 3
  max_rules: 64
  random_rules: 16
  strength_rate: 0.05
  sd_weight: 0.1
  bid_bias: inf
  strength_conflict: true
  activity_rate: 0.5
  initial:
    survivors: 0.0
    default: 0.5
    random: 0.5
    cases: 0.0
  restart:
    policy: paper
    paper:
      survivors: 0.5
      default: 0.25
      random: 0.25
      cases: 0.0
    case:
      survivors: 0.25
      default: 0.125
      random: 0.125
      cases: 0.5
    nearest_cases: 5
  operators:
    crossover: 0.8
    clustering: false
    mutation: 0.02
    creep: 0.05
    lamarckian: false
    specialize: 0.5
    generalize: 0.5
    avoid: 0.3
    merge: 0.2
    delete: true
    new_rules: 2
    incubation: 5
    delete_activity: 0.1
    delete_strength: 0.15
    high_payoff: 0.9
    low_payoff: 0.3
    offspring:
    - crossover
    - mutation
    - creep
    - dedupe
    - cap
    lamarckian_operators:
    - specialize
    - generalize
    - avoid
    - merge
  robust:
    models: 1
    spread: 0.0
  hypothesis_every: 10
  hypothesis_top: 0.2
  hypothesis_episodes: 100
  adopt_episodes: 100
monitor:
  window: 50
  alpha: 0.05
  test_every: 25
  detector: paper
  glr_threshold: 18.0
  speed: true
  turn: false
  model:
    window: 40
    check_every: 10
    min_episodes: 24
    calibrate_after: 24
    candidates:
    - speed_lag
    - turn_rate_limit
    - drag
    - current
    - actuation_delay
    - lateral_slip
    - sensor_bias
    - acceleration_limit
    - turn_acceleration
    - speed_turn_limit
    - lag_by_speed
    performance_window: 30
    performance_alpha: 0.01
  calibration:
    refit_first: 100
    refit_factor: 4
  observation:
    position_sd: 5.0
    heading_sd_deg: 1.0
    pose_every: 1
    dropout: 0.05
diagnosis:
  candidates:
  - speed_lag
  - turn_rate_limit
  - drag
  - current
  - actuation_delay
  - lateral_slip
  - sensor_bias
  - acceleration_limit
  - turn_acceleration
  - speed_turn_limit
  - lag_by_speed
  episodes: 400
  random_strategies: 5
  min_closure: 0.2
  alpha: 0.01
  bootstrap: 200
  k: 5
  privileged: false
anytime: null
