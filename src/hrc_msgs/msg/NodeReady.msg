# One node's readiness for an episode, on /hrc/ready (reliable, transient local: a node that
# joins late still sees every node's last word). The world starts its episode clock once every
# node it waits for has said ready = true.

std_msgs/Header header
# The node's name, e.g. "planner", "human", "belief_tracker".
string node
# True once the node can take part in the episode (inputs flowing, model warmed up).
bool ready
# What it is waiting for while not ready, or what it is ready with.
string detail
