"""Quarter-car plant, road profiles, scenarios, closed-loop runner and scores: no ROS."""
