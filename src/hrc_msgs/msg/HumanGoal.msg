# Ground truth of a simulated human's current goal. For evaluation only: the belief and
# planner nodes never subscribe to it (the oracle baseline is the one exception).

uint8 REACH = 0
uint8 GRASP = 1
uint8 CARRY = 2
uint8 IDLE = 3

std_msgs/Header header
string human_id
# Object the human is reaching for or carrying (empty when idle).
string goal_id
uint8 phase
