"""hrc_prm: the UR5e and scene model, and a cached joint-space probabilistic roadmap.

Pure Python + numpy (no rclpy): the simulator, the planner and the tests take the robot and
the scene from here.
"""

__version__ = "0.1.0"
