"""
Test-wide isolation: every test run gets its own ROS domain, discovery on localhost only.

Set before anything imports rclpy, so parallel runs on one machine never see each other:
the domain is one that no other test run or benchmark on this machine holds
(suspension_msgs_py/ros/domains.py), unless ROS_DOMAIN_ID is set already. Under
pytest-xdist (``make test`` runs two workers) each worker claims a domain of its own: the
workers inherit the environment of the process that started them, and two workers sharing
one domain would see each other's graphs. A ROS_DOMAIN_ID the user set is then used by no
worker (it cannot serve two). The node logs of graph runs go into the session's own
temporary folder, removed with it: a failed (or fault-injected) run keeps its logs there,
not in the system's temp folder.
"""

import os

import pytest
from suspension_msgs_py.ros.domains import claim_domain

if 'ROS_DOMAIN_ID' not in os.environ or 'PYTEST_XDIST_WORKER' in os.environ:
    os.environ['ROS_DOMAIN_ID'] = str(claim_domain())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')


@pytest.fixture(autouse=True, scope='session')
def graph_logs_in_the_session_folder(tmp_path_factory):
    """Send the graph runs' temporary log folders into the session's temporary folder."""
    from suspension_sim.app import graph     # imports rclpy: only once the domain is set

    graph.LOGS_PARENT = str(tmp_path_factory.mktemp('graph-logs'))
    yield
    graph.LOGS_PARENT = None
