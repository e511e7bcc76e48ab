"""ROS-free core of gaze-based shared autonomy: device model, AoI, features, HMMs, estimators,
arbitration. Imports neither rclpy nor any message package (tests/test_architecture.py)."""
