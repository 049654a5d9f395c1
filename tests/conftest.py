"""
Test-wide isolation: every test run gets its own ROS domain, discovery on localhost only.

Set before anything imports rclpy, so parallel runs on one machine never see each other:
the domain is one that no other test run or benchmark on this machine holds
(suspension_msgs_py/ros/domains.py), unless
ROS_DOMAIN_ID is set already.
"""

import os

from suspension_msgs_py.ros.domains import claim_domain

if 'ROS_DOMAIN_ID' not in os.environ:
    os.environ['ROS_DOMAIN_ID'] = str(claim_domain())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
