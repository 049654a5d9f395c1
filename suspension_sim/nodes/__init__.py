"""ROS 2 nodes of the physics: the road and the plant (thin shells)."""
