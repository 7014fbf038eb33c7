# Defaults of the hrc_sim human node (ros2 run hrc_sim human --help describes each).
/**:
  ros__parameters:
    scenario: "default"          # hrc_prm scenario name or path (start, drop-off, cans)
    human_ids: ""                # comma-separated hands to simulate; "" = every human
    seed: 0                      # episode seed; hand i uses a seed derived from it
    speed: 0.5                   # m/s along the straight reach
    noise: 0.01                  # m/sqrt(s), Gaussian (Wiener) noise on the hand
    linger: 0.4                  # s held at a can to grasp it
    drop_pause: 0.2              # s held at the drop-off
    start_delay: 0.5             # s after the first /scene before the first reach
    wait_for_subscribers: 0      # hold still until each hand topic has this many subscribers
    wait_for_goal_subscribers: 0 # ... and each true_goal topic this many (run_stack: the recorder)
    wait_for_belief_subscribers: 0 # ... and each goal_belief topic this many (run_stack: planner + recorder)
    wait_for_start: false        # hold still until /task_status says started (run_stack: true)
    erratic_switch_prob: 0.0     # probability that a reach switches goal half-way
    motion: "straight"           # reach model: straight or minjerk (curved, bell-shaped speed)
    curvature: 0.25              # minjerk: sideways bow, fraction of the reach length
    hesitate_prob: 0.0           # minjerk: probability a reach stops and doubles back
    reaction: "oblivious"        # how the person reacts to the arm: oblivious, typical, yielding, assertive
    reaction_slow_distance_m: -1.0   # the preset's values unless >= 0 (see the README)
    reaction_stop_distance_m: -1.0
    reaction_min_speed_factor: -1.0
    reaction_target_clear_m: -1.0
    reaction_patience_s: -1.0
    reaction_rechoose_prob: -1.0
    reaction_claim_distance_m: -1.0
    reaction_detour_gain: -1.0
    rate_hz: 50.0                # hand points per second (fixed step 1/rate_hz)
    max_catchup_steps: 25        # steps run in one tick when the timer lags wall time (0.5 s)
    log_throttle_s: 2.0          # s between repeated log lines of one kind
