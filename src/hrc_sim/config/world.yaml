# Defaults of the hrc_sim world node (ros2 run hrc_sim world --help describes each).
/**:
  ros__parameters:
    scenario: "default"          # hrc_prm scenario name or path to a scenario YAML
    dt: 0.01                     # s, fixed simulation step
    rate_hz: 100.0               # timer rate; /joint_states is published once per tick
    max_catchup_steps: 50        # steps run in one tick when the timer lags wall time (0.5 s)
    status_rate_hz: 5.0          # /task_status (also published on every change)
    markers_rate_hz: 10.0        # /markers
    diagnostics_rate_hz: 1.0     # /diagnostics (also published after a rejected input)
    grasp_approach_radius: 0.10  # m, arm contact with a can this close to the TCP is a grasp
    hand_grasp_dwell: 0.1        # s a hand stays within D_g of a can, nearly still, to take it
    hand_grasp_still: 0.02       # m, largest hand motion during that dwell
    stop_on_reject: true         # a rejected trajectory brings the arm to a stop
    # speed and separation monitoring (docs/SAFETY.md): S_p = S_h + S_r + S_s + C + Z_d + Z_r
    safety_enabled: true
    safety_human_speed: 2.0      # K, m/s: ISO 13855 approach speed of a hand near the hazard
    safety_reaction_time: 0.1    # T_r, s: hand topic period + DDS latency + control step
    safety_intrusion: 0.0        # C, m: the hand sphere (radius 0.05 m) bounds the hand
    safety_human_uncertainty: 0.02   # Z_d, m
    safety_robot_uncertainty: 0.01   # Z_r, m
    safety_hysteresis: 0.05      # m of extra separation to speed up again / resume
    safety_stale_hand_after_s: 0.1   # s; older hand samples widen S_p by K * age (0 = off)
    # evasive retreat (docs/SAFETY.md): back away from a hand that closes on the arm
    retreat_enabled: true
    retreat_distance: 0.25       # m, a hand closing on the arm within this clearance triggers
    retreat_lead_time: 0.6       # s, a hand triggers within its closing speed x this (if farther)
    retreat_keep_out: 0.10       # m, a hand within this clearance triggers, closing or not
    retreat_closing_speed: 0.05  # m/s of hand speed toward the arm that counts as closing
    command_timeout_s: 0.2       # dead-man: no trajectory for this long while moving -> stop
    # input rules (stamp 0 = unstamped, accepted; see docs/SAFETY.md)
    max_stamp_future_s: 0.1      # s
    max_stamp_age_s: 0.5         # s, trajectories
    max_hand_age_s: 0.2          # s, hand points
    workspace_margin: 0.5        # m around the table footprint (floor to 1.5 m above the top)
    log_throttle_s: 2.0          # s between repeated log lines of one kind
    summary_path: ""             # write the episode summary JSON here (done and on exit)
    trace_path: ""               # write a JSON-lines trace here (for render_episode)
    trace_rate_hz: 20.0          # trace lines per simulated second
    wait_for_ready: ""           # nodes that must say ready on /hrc/ready first ("" = start at once)
