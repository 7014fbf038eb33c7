# Defaults of the hrc_sim world node (ros2 run hrc_sim world --help describes each).
/**:
  ros__parameters:
    scenario: "default"          # hrc_prm scenario name or path to a scenario YAML
    dt: 0.01                     # s, fixed simulation step
    rate_hz: 100.0               # timer rate; /joint_states is published once per tick
    max_catchup_steps: 5         # steps run in one tick when the timer lags wall time
    status_rate_hz: 5.0          # /task_status (also published on every change)
    markers_rate_hz: 10.0        # /markers
    diagnostics_rate_hz: 1.0     # /diagnostics (also published after a rejected input)
    grasp_approach_radius: 0.10  # m, arm contact with a can this close to the TCP is a grasp
    hand_grasp_dwell: 0.1        # s a hand stays within D_g of a can, nearly still, to take it
    hand_grasp_still: 0.02       # m, largest hand motion during that dwell
    stop_on_reject: true         # a rejected trajectory brings the arm to a stop
    log_throttle_s: 2.0          # s between repeated log lines of one kind
    summary_path: ""             # write the episode summary JSON here (done and on exit)
    trace_path: ""               # write a JSON-lines trace here (for render_episode)
    trace_rate_hz: 20.0          # trace lines per simulated second
