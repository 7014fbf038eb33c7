# Defaults of `ros2 run hrc_planner planner` (see `planner --help` and src/hrc_planner/README.md).
/**:
  ros__parameters:
    scenario: default
    algorithm: despot
    control_period_s: 0.1
    # DESPOT stops at 12 trials or after 70 ms, whichever comes first: 12 trials is what the
    # experiment runner measures (more trials were not better, src/hrc_planner/README.md,
    # "Trial budget"); the wall budget keeps a loaded machine inside the 0.1 s step.
    time_budget_s: 0.07
    trials_per_step: 12
    num_scenarios: 48
    search_depth: 40
    pruning: 0.0
    # The planner's decision rules (src/hrc_planner/README.md, "How the decision rules were
    # chosen"); the same defaults as hrc_planner.pomdp.decision_rules.DecisionRules (tested).
    default_fallback: false
    shield_relative: true
    shield_band_escape: false
    commit_heading: true
    shield_stopping: true
    stopping_margin: 0.03
    num_particles: 500
    # the world's speed and separation monitor in the model (its values: config/world.yaml's
    # safety_human_speed, safety_reaction_time, safety_intrusion + both uncertainties)
    model_safety_layer: false
    model_safety_leaf: false
    model_safety_leaf_offset_m: 0.2
    model_safety_leaf_slope_m: 0.8
    model_safety_leaf_floor: 0.1
    model_safety_human_speed: 2.0
    model_safety_reaction_time: 0.1
    model_safety_margin: 0.03
    max_targets: 6            # DESPOT searches the nearest this many cans (+ heading, retreat, brake); 0: all
    discount: 0.98
    r_goal: 100.0
    r_person_goal: 100.0      # a can the person takes counts as the robot's: the table is cleared together
    r_obs: -100.0
    r_hum: -500.0
    r_sb: -2.0
    r_t: -1.0
    d_hum: 0.0
    d_far: 0.0
    # The planner's model of the hand (hrc_sim's nominal human).
    model_human_speed: 0.5
    model_human_noise: 0.01
    model_human_reaction: false        # the model's hands react as hrc_sim's typical person
    model_human_slow_distance_m: 0.45
    model_human_stop_distance_m: 0.20
    model_human_min_speed_factor: 0.4
    model_human_target_clear_m: 0.25
    # Watchdogs (brake on stale input). The human publishes hand points at 50 Hz and the
    # belief tracker a belief per hand point: 0.1 s is 5 missed messages and leaves time to
    # stop within 0.3 s of a source dying when the arm is slow (from full speed the
    # acceleration limit alone takes 0.5 s); the world publishes joint states at 100 Hz.
    hand_timeout_s: 0.1
    joint_timeout_s: 0.3
    belief_timeout_s: 0.1
    watchdog_period_s: 0.02
    # Input checks: stamps, workspace of the hand (the table grown by the margin, up to the
    # height above the table top), throttle of the rejection log lines.
    max_stamp_age_s: 1.0
    max_stamp_future_s: 0.5
    workspace_margin_m: 1.0
    workspace_height_m: 1.5
    log_throttle_s: 2.0
    n_prm: 1000
    k: 10
    roadmap_seed: 0
    cache_dir: ""
    seed: 0
    command: true
    # The search runs in a worker process of its own: the node's callbacks (joint states at
    # 100 Hz, hands and beliefs at 50 Hz, the watchdog) cannot take its CPU time or its GIL.
    decision_worker: process
    executor: events
    summary_path: ""
