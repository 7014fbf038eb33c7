# One human's belief over which object it is reaching for (MaxEnt IOC goal inference).

# stamp is the stamp of the hand point the belief was computed from; frame_id "world".
std_msgs/Header header
# The human this belief is about (e.g. "human").
string human_id
# Candidate goals (ids of objects on the table) and their probabilities; same length,
# probabilities sum to 1 (an empty list means no goal is left).
string[] goal_ids
float64[] probabilities
# Start of the current reach (when p_0 was last reset).
builtin_interfaces/Time reach_start
# Hand points accepted into this reach.
uint32 points_in_reach
# True when the hand is stale and the belief is decaying toward the prior.
bool stale
