# What the planner decided in one control step, and what the decision cost.

std_msgs/Header header
# Algorithm name: "despot", "predict_then_act", "greedy" or "oracle".
string algorithm
# Action kind: "move_to_goal", "move_to_node", "brake" (SB) or "idle".
string action
# Target object id for move_to_goal (empty otherwise), roadmap node for move_to_node (-1 otherwise).
string target_id
int32 target_node
# Wall time spent deciding this step, seconds.
float64 planning_time_s
# Search statistics (zero for planners without a tree).
uint32 trials
uint32 scenarios
uint32 tree_nodes
uint32 tree_depth
# Root lower and upper bounds on the discounted return.
float64 root_lower
float64 root_upper
# Why the planner braked without searching (e.g. "stale hand"), empty when it planned.
string reason
