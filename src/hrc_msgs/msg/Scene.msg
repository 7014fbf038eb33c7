# The static scene and the objects still on the table. Published transient local by the
# world; republished whenever an object is removed.

# frame_id is "world" (see the README); stamp is when the scene last changed.
std_msgs/Header header
# Scenario name (or file) this scene was loaded from.
string scenario
# Table top: pose of the box centre in world, and its full size (x, y, z), metres.
geometry_msgs/Pose table_pose
geometry_msgs/Vector3 table_size
# Objects still on the table, in ascending id order.
SceneObject[] objects
# Ids of the humans in the scene (their hand topics are /<id>/hand, e.g. "human").
string[] human_ids
