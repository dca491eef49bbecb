"""mechacell: piezo active vibration control and learned inverse kinematics for the
robotic milling cell."""

__version__ = "0.1.0"
