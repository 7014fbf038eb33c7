# The node's parameters: type, description and validation (hrc_common.params, after
# generate_parameter_library); the shipped values are in the node's config/<node>.yaml.

scenario:
  type: str
  description: hrc_prm scenario of the world
  constraint: a scenario name (default, cans12, cans24, two_humans) or a scenario YAML path

dt:
  type: float
  description: simulation step, s
  range: [0.0001, 1.0]

rate_hz:
  type: float
  description: timer rate; /joint_states once per tick
  range: [1.0, 10000.0]

max_catchup_steps:
  type: int
  description: most steps run in one tick when the timer lags wall time
  range: [1, 1000]

status_rate_hz:
  type: float
  description: /task_status rate (also sent on every change)
  range: [0.1, 1000.0]

markers_rate_hz:
  type: float
  description: /markers rate (0 = off)
  range: [0.0, 1000.0]

diagnostics_rate_hz:
  type: float
  description: /diagnostics rate (also sent after a rejected input)
  range: [0.01, 100.0]

grasp_approach_radius:
  type: float
  description: m; arm contact with a can whose grasp point is this close to the TCP is a grasp
  range: [0.0, 1.0]

hand_grasp_dwell:
  type: float
  description: s a hand must stay within D_g of a can, nearly still, to take it
  range: [0.0, 10.0]

hand_grasp_still:
  type: float
  description: m, largest hand motion allowed during that dwell
  range: [0.0, 1.0]

stop_on_reject:
  type: bool
  description: stop the arm when a trajectory is rejected

safety_enabled:
  type: bool
  description: speed and separation monitoring (docs/SAFETY.md)

safety_human_speed:
  type: float
  description: K, human approach speed in S_p, m/s (ISO 13855)
  range: [0.0, 10.0]

safety_reaction_time:
  type: float
  description: T_r, reaction time in S_p, s
  range: [0.0, 10.0]

safety_intrusion:
  type: float
  description: C, intrusion distance in S_p, m
  range: [0.0, 1.0]

safety_human_uncertainty:
  type: float
  description: Z_d, hand position uncertainty in S_p, m
  range: [0.0, 1.0]

safety_robot_uncertainty:
  type: float
  description: Z_r, arm position uncertainty in S_p, m
  range: [0.0, 1.0]

safety_hysteresis:
  type: float
  description: m of extra separation to speed up again / resume
  range: [0.0, 1.0]

safety_stale_hand_after_s:
  type: float
  description: s; an older hand sample widens S_p by K * age (0 = off)
  range: [0.0, 10.0]

retreat_enabled:
  type: bool
  description: evasive retreat from a closing hand (hrc_sim.retreat; needs safety_enabled)

retreat_distance:
  type: float
  description: m; a hand closing on the arm within this clearance triggers
  range: [0.0, 2.0]

retreat_lead_time:
  type: float
  description: s; a fast hand triggers within its closing speed times this, if beyond retreat_distance
  range: [0.0, 10.0]

retreat_keep_out:
  type: float
  description: m; a hand within this clearance triggers, closing or not
  range: [0.0, 2.0]

retreat_closing_speed:
  type: float
  description: m/s of hand speed toward the arm that counts as closing
  range: [0.0, 10.0]

command_timeout_s:
  type: float
  description: 'dead-man: no accepted trajectory for this long while the arm moves -> stop (0 = off)'
  range: [0.0, 60.0]

max_stamp_future_s:
  type: float
  description: reject messages stamped later than now + this, s
  range: [0.0, 60.0]

max_stamp_age_s:
  type: float
  description: reject trajectories stamped earlier than now - this, s
  range: [0.0, 60.0]

max_hand_age_s:
  type: float
  description: reject hand points stamped earlier than now - this, s
  range: [0.0, 60.0]

workspace_margin:
  type: float
  description: m; hand points outside the table footprint grown by this are rejected
  range: [0.0, 10.0]

log_throttle_s:
  type: float
  description: s between repeated log lines of one kind
  range: [0.0, 3600.0]

summary_path:
  type: str
  description: write the episode summary JSON here (at done; on exit if not done)
  constraint: a file path; '' = off

trace_path:
  type: str
  description: write a JSON-lines trace here for render_episode
  constraint: a file path; '' = off

trace_rate_hz:
  type: float
  description: trace lines per simulated second
  range: [0.1, 1000.0]

wait_for_ready:
  type: str
  description: nodes that must say ready on /hrc/ready before the episode clock starts
  constraint: comma-separated node names, e.g. human,belief_tracker,planner; '' = start at once
