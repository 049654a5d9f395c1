"""The ROS 2 controller node (a thin shell around the laws)."""
