"""Live view of the graph in Foxglove: ROS-free conversions (convert) from our message fields to Foxglove schema objects."""
