"""ROS 2 nodes of the bag format: the recorder and the player (thin shells)."""
