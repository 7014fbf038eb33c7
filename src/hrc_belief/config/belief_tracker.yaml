# Parameters of the belief_tracker node (the one place their defaults live; the node reads
# this file for its declarations and --help). Units SI.
/**:
  ros__parameters:
    # Humans to track: hand on /<id>/hand, belief on /<id>/goal_belief. ["*"]: the ids
    # listed in /scene's human_ids (e.g. human_1, human_2 in the two_humans scenario).
    human_ids: ["human"]
    # MaxEnt IOC rationality, 1/m, at the reference hand noise noise_ref. Fitted by maximum
    # likelihood with calibrate_belief on hrc_sim's human core (default/cans12/cans24,
    # training seeds 1000+); equals hrc_belief.goal_inference.DEFAULT_BETA.
    beta: 4900.0
    adapt_to_noise: true      # scale beta by (noise_ref / estimated hand noise)^2
    noise_ref: 0.01           # m/sqrt(s): the hand noise beta was fitted at (hrc_sim's default)
    noise_gain: 0.05          # weight of one sample in the running noise estimate
    # Reset rules (see the README). rest_speed/rest_time_s/turn_cos chosen by the same fit.
    rest_speed: 0.15          # m/s: a slower step is "still"
    rest_time_s: 0.1          # still this long => new reach at the rest point
    turn_cos: 0.0             # step direction vs reach direction below this => turned around
    min_reach_m: 0.05         # the turn test needs a reach at least this long
    grasp_radius_m: 0.15      # a removed can this close to the hand was grasped by it
    # Staleness: no accepted hand point for stale_timeout_s => publish decaying beliefs
    # (stale=True) at stale_rate_hz, tempered toward the prior with time constant decay_tau_s.
    stale_timeout_s: 0.5
    decay_tau_s: 1.0
    stale_rate_hz: 10.0
    # Input checks: stamps older than max_age_s or further than max_future_s ahead of the
    # node's clock are dropped; so are points outside the workspace box (the scene's table
    # grown by workspace_margin_m; z up to workspace_height_m above the table top).
    max_age_s: 1.0
    max_future_s: 0.5
    workspace_margin_m: 1.0
    workspace_height_m: 1.5
    # The goal point of a can: base centre + goal_height_fraction * height (1.0 = the top
    # centre, hrc_prm's grasp point that the simulated hand reaches for).
    goal_height_fraction: 1.0
    frame_id: "world"
    marker_topic: "/markers"
    diagnostics_period_s: 1.0
    log_throttle_s: 2.0
