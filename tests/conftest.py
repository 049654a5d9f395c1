"""Test-wide isolation: every test run gets its own ROS domain, discovery on localhost only.

Set before anything imports rclpy, so parallel runs on one machine never see each other.
"""

import os

os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 90 + 5))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
