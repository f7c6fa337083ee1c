# The normal case: target speed N(250, 33.3). Units: distance units and decision steps.
name: normal
seed: 0

world:
  task:
    steps: 20                 # decision steps per episode (the paper's 20)
    tracking_distance: 1500   # the target counts as tracked within this range
    sensor_range: 3000        # beyond it the range sensor reads "out of range"
    placement_min: 500        # initial range ~ U[500, 1500], random bearing and headings
    placement_max: 1500
    detection_radius: 1000    # calibrated up from 800: at 800 naive pursuit was never caught, defaults scored > 0.6
    detection_p0: 1.0         # p = p0 (1 - d/R) (f + (1 - f) v/v_max) per step inside the radius; 1.0 makes speed near the target costly
    detection_floor: 0.0      # f: a motionless tracker is never seen. 0.2 makes the slow case reward its own strategy
                              # (+0.075) but 100-generation learning drops to 0.74; see the notes of the calibration
    tracker_max_speed: 600    # v_max in the detection formula (the top speed command)
    flee_speed: 900           # once detected the target flees at this speed, away from the tracker
    target_change_p: 0.3      # per step, chance of a new random-walk heading and speed
    target_max_turn_deg: 90   # a new heading is the current one +- up to this
    full_payoff_fraction: 0.75  # tracked >= 75% of the steps pays 1, else the fraction tracked
    sensors:
      range_rel_sd: 0.03      # "a few %" noise on numbers
      speed_rel_sd: 0.03
      angle_sd_deg: 3.0       # small angular noise on bearing and heading ...
      sector_error_p: 0.05    # ... plus occasional neighbour-sector errors
  target:
    mean: 250.0               # the monitored parameters of the target's speed distribution
    sd: 33.3
  physics:
    vehicle: boat             # boat: a vehicle made of forces (world/boat.py); ideal: the controller that realises the
                              # model's own lag and clamps (world/ideal.py), kept for comparison
    substeps: 8               # Pymunk steps per decision step
    boat:                     # forces in mass x distance / step^2; speed, turn rate and turning circle follow from them
      tracker:
        mass: 1.0
        moment: 1.0
        max_thrust: 400.0     # 0 -> 600 reaches 345, 538, 594 after 1, 2, 3 steps: thrust-limited up to 550,
        max_power: 220000.0   # then power-limited (thrust x speed); top speed 620, where thrust meets drag
        reverse: 0.5          # astern, half the thrust and power
        surge_linear: 0.2     # hull drag along the heading: 0.2 u + 6e-4 u^2 (336 at 600)
        surge_quadratic: 0.0006
        sway_linear: 6.0      # the keel: sideways drag 30 times the surge drag, quadratic too, so hard turns at speed skid
        sway_quadratic: 0.02
        yaw_linear: 4.0       # yaw damping
        yaw_quadratic: 2.0
        rudder_gain: 0.042    # rudder torque per unit forward speed per rad: no way, no turn
        max_rudder_deg: 35.0  # at 300 a 45 deg command is met in about a step, 90 deg in two; at 50, 16 deg/step
        speed_gain: 1.2       # autopilot: thrust = drag at the commanded speed + mass x gain x speed error
        heading_gain: 30.0    # autopilot: torque asked = moment x (gain x heading error - rate_gain x turn rate)
        rate_gain: 7.0
      target:
        mass: 1.0
        moment: 1.0
        max_thrust: 1600.0    # flees at 900: a faster boat, with a finer hull
        max_power: 600000.0
        reverse: 0.5
        surge_linear: 0.2
        surge_quadratic: 0.0004
        sway_linear: 6.0
        sway_quadratic: 0.02
        yaw_linear: 4.0
        yaw_quadratic: 2.0
        rudder_gain: 0.03     # at 250, full rudder holds about 50 deg/step; the random walk asks for up to 90: it turns late
        max_rudder_deg: 35.0
        speed_gain: 2.5       # a tighter speed loop: settles within 2% in two steps, where the monitor samples
        heading_gain: 30.0
        rate_gain: 7.0
    ideal:                    # vehicle: ideal only (the reference studies before the boat)
      tracker:
        mass: 1.0
        moment: 1.0
        max_thrust: 700.0       # accel limit 700/step^2: above what the 1-step lag asks (<= 600), so the lag shapes speed
        max_torque: 60.0        # angular accel limit; the turn-rate limit binds first
        speed_time_constant: 1.0  # speed follows the command as a first-order lag of 1 step
        max_turn_rate_deg: 45.0   # turn-rate limit per decision step (a 90 deg command takes 2 steps)
      target:
        mass: 1.0
        moment: 1.0
        max_thrust: 1400.0      # above what the 0.5-step lag asks when fleeing (~1300/step^2)
        max_torque: 60.0
        speed_time_constant: 0.5
        max_turn_rate_deg: 60.0   # the random walk asks for up to 90 deg: the target turns late
    effects: {}               # none of the catalogue (current, drag, actuation_delay, lateral_slip, sensor_bias)
    obstacles:                # static rocks and shores (world/obstacles.py); none in the normal case
      rocks: []
      shores: []
      agent_radius: 20.0
      friction: 0.5
  model:
    substeps: 8               # used only with continuous extensions; as many as the physics world, so fitted lags are physical
    extensions: {}            # the plain kinematic model: instant turns and speed changes

evaluation:
  episodes: 1000
  batch: 1000                 # episodes stepped together in one space / one numpy batch

learning:                     # SAMUEL (learning/config.py holds every setting; these are the ones we chose against data)
  population: 50              # the paper: 50 strategies x 20 episodes = 1000 model episodes per generation
  episodes: 20
  selection: sus              # proportional (G91); rank and S97's threshold are options, neither helped here
  elitism: 3                  # the 3 best survive: fitness from 20 episodes is noisy (sd ~0.06), and one elite lost
                              # good strategies; calibrated model, 10 seeds, 400 generations: 0.948 against 0.921
  baseline_rate: 0.0          # S97's moving fitness baseline: better late (0.956 at 600 generations), worse early
                              # (0.854 against 0.882 at 100), and Table 1's epochs are short
  strength_conflict: true     # SAMUEL's conflict resolution by rule strength. Calibrated model, 5 seeds, physics score
                              # with / without it: 0.913 / 0.882 at 100 generations, 0.968 / 0.947 at 500 (ablation-*)
  operators:
    clustering: false         # crossover clustering (rules that fired together stay together). Calibrated model, 5 seeds,
                              # against it: 0.859 with, 0.913 without at 100 generations; 0.957 and 0.968 at 500. Off
                              # (experiments/results/ablation-100 and -500 give the runs with it switched back on)
    lamarckian: false         # SPECIALIZE, GENERALIZE, AVOID, MERGE (and DELETE). Calibrated model, elitism 3, 5 seeds,
                              # with / without them: 0.915 / 0.913 at 100 generations, 0.936 / 0.968 at 500 (ablation-*):
                              # no gain early, a loss late, and the rules they add (up to the cap of 64) make every
                              # generation dearer. With clustering on they had gained at 400 (0.945 against 0.930)
    offspring: [crossover, mutation, creep, dedupe, cap]   # what makes a child, in order: SAMUEL's, which runs as one
                              # compiled call; another order (cap must follow crossover) calls the operators one by one
    lamarckian_operators: [specialize, generalize, avoid, merge]   # which make new rules when lamarckian is on
