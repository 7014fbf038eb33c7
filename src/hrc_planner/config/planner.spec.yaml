# The node's parameters: type, description and validation (hrc_common.params, after
# generate_parameter_library); the shipped values are in the node's config/<node>.yaml.

scenario:
  type: str
  description: scenario to plan in (must match the world's)
  constraint: a scenario name (default, cans12, cans24, two_humans) or a scenario YAML path

algorithm:
  type: str
  description: the decision maker (oracle reads /<human>/true_goal; clairvoyant is for the headless runner only)
  choices: [despot, predict_then_act, greedy, oracle, clairvoyant]

control_period_s:
  type: float
  description: control step, s
  range: [0.01, 10.0]

time_budget_s:
  type: float
  description: 'DESPOT wall-time budget per decision, s (0: none; with trials_per_step the first reached
    ends the search)'
  range: [0.0, 10.0]

trials_per_step:
  type: int
  description: 'DESPOT trial budget per decision (0: none, time_budget_s alone)'
  range: [0, 1000000]

num_scenarios:
  type: int
  description: DESPOT scenarios K
  range: [1, 100000]

search_depth:
  type: int
  description: DESPOT search depth (steps)
  range: [1, 1000]

pruning:
  type: float
  description: DESPOT pruning constant lambda
  range: [0.0, 1000000.0]

default_fallback:
  type: bool
  description: DESPOT returns the default policy's action when the default policy's root value beats every
    searched action's (the C++ rule)

shield_relative:
  type: bool
  description: 'DESPOT''s shield blocks a move within D_far of a hand only if it ends nearer the hand
    than braking would (off: nearer than the arm is now)'

shield_band_escape:
  type: bool
  description: 'with the relative shield, an arm just outside D_hum may back away from a hand (off: it
    stands)'

commit_heading:
  type: bool
  description: 'DESPOT''s leaf value first finishes the can the arm heads for, then goes nearest-first
    (off: nearest-first from the leaf)'

shield_stopping:
  type: bool
  description: DESPOT's shield also brakes a move from whose new speed the brake would pass within D_hum
    (+ stopping_margin) of a hand

stopping_margin:
  type: float
  description: metres added to D_hum in the stopping test of shield_stopping (the world's arm stops a
    little later than the model's)
  range: [0.0, 1.0]

model_safety_layer:
  type: bool
  description: DESPOT's model caps the arm's path speed as the world's speed and separation monitor
    does (kernels._ssm_cap)

model_safety_leaf:
  type: bool
  description: DESPOT's leaf value times each leg of the arm's plan under the world's speed and
    separation monitor, against where the people's hands will be (kernels._leg_time)

model_safety_leaf_offset_m:
  type: float
  description: the leaf's monitor stops the arm at this tool-hand distance, m (scale = (d - offset)
    / slope; scripts/fit_monitor_leaf.py fits both to the world)
  range: [0.0, 2.0]

model_safety_leaf_slope_m:
  type: float
  description: metres of tool-hand distance per unit of the leaf's speed scale
  range: [0.01, 10.0]

model_safety_leaf_floor:
  type: float
  description: the smallest speed scale the leaf times a leg at (the arm creeps or waits)
  range: [0.01, 1.0]

model_safety_human_speed:
  type: float
  description: the model's monitor's hand approach speed K, m/s (the world's safety_human_speed)
  range: [0.0, 10.0]

model_safety_reaction_time:
  type: float
  description: the model's monitor's reaction time T_r, s (the world's safety_reaction_time)
  range: [0.0, 2.0]

model_safety_margin:
  type: float
  description: the model's monitor's C + Z_d + Z_r, m (the world's intrusion and uncertainties)
  range: [0.0, 1.0]

max_targets:
  type: int
  description: DESPOT's tree holds the nearest this many remaining cans (by the arm's arrival time),
    the can it heads for, the retreat and the brake (0 = every can)
  range: [0, 1000]

num_particles:
  type: int
  description: particles drawn from the goal belief each step
  range: [1, 1000000]

discount:
  type: float
  description: discount factor gamma
  range: [1.0e-06, 1.0]

r_goal:
  type: float
  description: 'R_goal: reward for taking a can'
  range: [0.0, 1000000.0]

r_person_goal:
  type: float
  description: 'reward for a can a person takes: the team''s progress (0: only the robot''s cans count, as in the paper)'
  range: [0.0, 1000000.0]

r_obs:
  type: float
  description: 'R_obs: penalty within D_obs of the table or a can'
  range: [-1000000.0, 0.0]

r_hum:
  type: float
  description: 'R_hum: penalty for a moving arm within D_hum of a hand'
  range: [-1000000.0, 0.0]

r_sb:
  type: float
  description: 'R_SB: penalty of the sudden brake'
  range: [-1000000.0, 0.0]

r_t:
  type: float
  description: 'R_t: penalty per step'
  range: [-1000000.0, 0.0]

d_hum:
  type: float
  description: 'D_hum, m (0: the scenario''s)'
  range: [0.0, 2.0]

d_far:
  type: float
  description: 'D_far, m, reactive stop distance of the rollout policy (0: the scenario''s)'
  range: [0.0, 2.0]

model_human_speed:
  type: float
  description: hand speed in the planner's model of the human, m/s
  range: [0.01, 10.0]

model_human_noise:
  type: float
  description: hand noise in the planner's model of the human, m/sqrt(s)
  range: [0.0, 1.0]

model_human_reaction:
  type: bool
  description: the model's hands react to the arm's tool point as hrc_sim's person does (slow near
    a moving arm, wait while it is at their can; kernels._reaction_factor)

model_human_slow_distance_m:
  type: float
  description: the model's hand slows within this distance of a moving tool, and waits for a tool at
    its can from this near it, m (the human's reaction_slow_distance_m)
  range: [0.0, 5.0]

model_human_stop_distance_m:
  type: float
  description: the model's hand stops within this distance of a moving tool, m
  range: [0.0, 5.0]

model_human_min_speed_factor:
  type: float
  description: the model's hand's speed fraction just outside model_human_stop_distance_m
  range: [0.01, 1.0]

model_human_target_clear_m:
  type: float
  description: the model's hand waits while the tool is this near its can, m
  range: [0.0, 5.0]

hand_timeout_s:
  type: float
  description: 'brake when no valid hand point arrived for this long, s (0: off)'
  range: [0.0, 60.0]

joint_timeout_s:
  type: float
  description: brake when no valid joint state arrived for this long, s
  range: [0.001, 60.0]

belief_timeout_s:
  type: float
  description: 'brake when no valid goal belief arrived for this long, s (0: off)'
  range: [0.0, 60.0]

watchdog_period_s:
  type: float
  description: 'node: period of the input-age watchdog between control steps, s'
  range: [0.001, 10.0]

max_stamp_age_s:
  type: float
  description: inputs stamped longer ago than this are dropped, s
  range: [0.0, 3600.0]

max_stamp_future_s:
  type: float
  description: inputs stamped further ahead than this are dropped, s
  range: [0.0, 3600.0]

workspace_margin_m:
  type: float
  description: hand points beyond the table grown by this are dropped, m
  range: [0.0, 10.0]

workspace_height_m:
  type: float
  description: '... or higher than this above the table top, m'
  range: [0.0, 10.0]

log_throttle_s:
  type: float
  description: s between repeated log lines of one kind
  range: [0.0, 3600.0]

n_prm:
  type: int
  description: roadmap size N_PRM
  range: [10, 1000000]

k:
  type: int
  description: roadmap neighbours k
  range: [1, 100]

roadmap_seed:
  type: int
  description: roadmap sampling seed
  range: [0, 4294967295]

cache_dir:
  type: str
  description: roadmap cache folder
  constraint: a folder; '' = $HRC_CACHE_DIR or ~/.cache/hrc

seed:
  type: int
  description: planner random seed
  range: [0, 4294967295]

command:
  type: bool
  description: 'node: publish trajectories (false: plan and report only)'

decision_worker:
  type: str
  description: 'node: where the search runs: process (a worker process of its own, so the node''s I/O
    cannot take its CPU time) | thread (a thread of the node''s process)'
  choices: [process, thread]

executor:
  type: str
  description: 'node: rclpy executor: events (EventsExecutor) | single (SingleThreadedExecutor)'
  choices: [events, single]

summary_path:
  type: str
  description: 'node: write counters and every decision''s time and trials here as JSON on exit'
  constraint: a file path; '' = off
