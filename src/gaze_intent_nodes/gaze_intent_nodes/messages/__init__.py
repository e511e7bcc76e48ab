"""Message converters of the ROS layer, one module per message family."""
