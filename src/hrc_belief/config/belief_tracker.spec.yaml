# The node's parameters: type, description and validation (hrc_common.params, after
# generate_parameter_library); the shipped values are in the node's config/<node>.yaml.

human_ids:
  type: list
  description: 'humans to track: hand on /<id>/hand, belief on /<id>/goal_belief'
  constraint: human ids; ['*'] = the ids /scene lists

hypotheses:
  type: list
  description: 'how hands may move, with prior weights: "ioc BETA RATE WEIGHT" (MaxEnt IOC, beta 1/m, goal-switch rate 1/s), "direction K WEIGHT" or "bow BETA OUTLIER WEIGHT" (bowed reach)'
  constraint: 1-128 hypotheses; beta, k, weight > 0, rate >= 0, 0 <= outlier < 1

hypothesis_memory:
  type: float
  description: weight of the reaches before the last in the learned hypothesis weights
  range: [0.0, 1.0]

score_gain:
  type: float
  description: learning rate of the hypothesis weights per grasped reach (0 = keep the prior)
  range: [0.0, 100.0]

direction_window_s:
  type: float
  description: velocity window of the direction hypotheses, s
  range: [0.0, 10.0]

rest_speed:
  type: float
  description: 'm/s: a slower step is ''still'''
  range: [0.0, 10.0]

rest_time_s:
  type: float
  description: still this long => a new reach at the rest point
  range: [0.0, 60.0]

turn_cos:
  type: float
  description: step direction against reach direction below this => turned around
  range: [-1.0, 1.0]

min_reach_m:
  type: float
  description: the turn test needs a reach at least this long, m
  range: [0.0, 10.0]

grasp_radius_m:
  type: float
  description: a removed can this close to the hand was grasped by it, m
  range: [0.0, 10.0]

stale_timeout_s:
  type: float
  description: 'no accepted hand point for this long => publish decaying beliefs (stale: true)'
  range: [0.0, 3600.0]

decay_tau_s:
  type: float
  description: time constant of that decay toward the prior, s
  range: [0.001, 3600.0]

stale_rate_hz:
  type: float
  description: rate of the stale beliefs
  range: [0.1, 1000.0]

max_age_s:
  type: float
  description: hand points stamped longer ago than this are dropped, s
  range: [0.0, 3600.0]

max_future_s:
  type: float
  description: hand points stamped further ahead than this are dropped, s
  range: [0.0, 3600.0]

workspace_margin_m:
  type: float
  description: points outside the scene's table grown by this are dropped, m
  range: [0.0, 10.0]

workspace_height_m:
  type: float
  description: '... or higher than this above the table top, m'
  range: [0.0, 10.0]

goal_height_fraction:
  type: float
  description: 'a can''s goal point: base centre + this x height (1: the top centre, hrc_prm''s grasp
    point)'
  range: [0.0, 1.0]

frame_id:
  type: str
  description: frame of the hand points and the beliefs
  constraint: a frame name

marker_topic:
  type: str
  description: topic of the belief's markers
  constraint: a topic name

diagnostics_period_s:
  type: float
  description: period of /diagnostics, s
  range: [0.05, 3600.0]

log_throttle_s:
  type: float
  description: s between repeated log lines of one kind
  range: [0.0, 3600.0]
