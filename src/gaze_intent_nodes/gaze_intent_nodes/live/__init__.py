"""Live view and operator video: ROS-free conversions from our message fields to Foxglove
schema objects (convert) and to a picture of the operator's screen (video)."""
