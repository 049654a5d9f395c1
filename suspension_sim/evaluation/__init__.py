"""Evaluation without ROS: the in-process reference, scores, bag analysis, report."""
