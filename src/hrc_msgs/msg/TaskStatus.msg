# Progress of the table-clearing task, published by the world.

std_msgs/Header header
# Objects still on the table.
string[] remaining_ids
# Objects taken so far, in the order they were taken, and the agent that took each
# ("robot" or a human id); same length.
string[] taken_ids
string[] taken_by
# Number of objects at the start of the episode.
uint32 total
# True once the episode's clock runs: the world waits until every node it was told to wait
# for is ready (hrc_msgs/NodeReady on /hrc/ready), then starts it.
bool started
# Time since the episode started, seconds.
float64 elapsed_s
# True once no object is left.
bool done
