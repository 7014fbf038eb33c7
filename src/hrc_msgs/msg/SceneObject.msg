# One graspable object on the table (a can): a vertical cylinder.

# Stable id, unique within a scenario and never reused in an episode (e.g. "can_3").
string id
# Centre of the cylinder's base (on the table top), in the scene's frame (world), metres.
geometry_msgs/Point position
# Cylinder radius, metres.
float64 radius
# Cylinder height, metres.
float64 height
