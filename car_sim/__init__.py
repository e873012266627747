"""car_sim: a ROS 2 vehicle simulator with a physical vehicle model."""

__version__ = "0.1.0"
