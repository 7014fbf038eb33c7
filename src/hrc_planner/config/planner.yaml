# Defaults of `ros2 run hrc_planner planner` (see `planner --help` and src/hrc_planner/README.md).
/**:
  ros__parameters:
    scenario: default
    algorithm: despot
    control_period_s: 0.1
    time_budget_s: 0.07
    trials_per_step: 0
    num_scenarios: 48
    search_depth: 40
    pruning: 0.0
    num_particles: 500
    discount: 0.98
    r_goal: 100.0
    r_obs: -100.0
    r_hum: -500.0
    r_sb: -2.0
    r_t: -1.0
    d_hum: 0.0
    d_far: 0.0
    lookahead_steps: 3
    hand_timeout_s: 0.5
    joint_timeout_s: 0.3
    n_prm: 1000
    k: 10
    roadmap_seed: 0
    cache_dir: ""
    seed: 0
    command: true
