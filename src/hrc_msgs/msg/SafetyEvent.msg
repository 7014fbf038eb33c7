# One safety-relevant event: a contact, a separation violation, a stop or slow-down, a retreat, a
# watchdog or a rejected input.

uint8 CONTACT = 0
uint8 SEPARATION_VIOLATION = 1
uint8 PROTECTIVE_STOP = 2
uint8 SPEED_REDUCTION = 3
uint8 WATCHDOG = 4
uint8 REJECTED_INPUT = 5
uint8 RESUME = 6
uint8 RETREAT = 7

# stamp is when the event was detected; frame_id "world".
std_msgs/Header header
uint8 kind
# The two parties, e.g. "arm:wrist_3_link" and "human" or "table" or "can_2"; agent_b may be empty.
string agent_a
string agent_b
# Separation at the event, metres (0 for a contact; NaN when not applicable).
float64 distance
# Human-readable detail (e.g. the rejected field, the watchdog's timeout).
string detail
