"""hrc_sim: the pybullet world and the simulated human (cores) and their ROS 2 nodes."""
