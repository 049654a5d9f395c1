"""
ROS domain ids that no other run of the project (tests, benchmarks, runs) here holds.

Each claim takes an exclusive lock on a file per domain and keeps it for the life of the
process, so two test sessions, or a test session and a benchmark, never share a domain
(no rclpy import here: it is used before rclpy is loaded).
"""

import fcntl
import os
import tempfile

FIRST_DOMAIN, LAST_DOMAIN = 5, 100     # 0-101 are safe with the default port mapping
_held = {}


def claim_domain() -> int:
    """Lock and return a free domain id, starting from one derived from the pid."""
    span = LAST_DOMAIN - FIRST_DOMAIN + 1
    start = os.getpid() % span
    for offset in range(span):
        domain = FIRST_DOMAIN + (start + offset) % span
        if domain in _held:
            continue
        path = os.path.join(tempfile.gettempdir(), f'active_suspension_ros_domain_{domain}.lock')
        handle = open(path, 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _held[domain] = handle
        return domain
    raise RuntimeError(f'no free ROS domain in {FIRST_DOMAIN}..{LAST_DOMAIN}')


DISCOVERY_VARIABLES = ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY')
_isolated = {}


def isolate_run(environ=os.environ) -> str:
    """
    Keep this process's runs to themselves, unless the user chose where they go.

    Sets, in ``environ`` (inherited by the node processes, read by ``rclpy.init``),
    ``ROS_DOMAIN_ID`` to a claimed free domain unless the user set it, and
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless the user set a discovery range
    (or static peers, or the older ``ROS_LOCALHOST_ONLY``). Two runs on one machine, or a
    run and any other ROS 2 system on the network, then never see each other's topics.
    Later calls keep what the first one chose. Returns a line saying how to join the run.
    """
    if 'ROS_DOMAIN_ID' not in environ:
        environ['ROS_DOMAIN_ID'] = str(claim_domain())
        _isolated['domain'] = 'claimed'
    if not any(name in environ for name in DISCOVERY_VARIABLES):
        environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        _isolated['range'] = 'localhost only'
    domain = environ['ROS_DOMAIN_ID']
    join = f'ROS_DOMAIN_ID={domain}'
    if 'ROS_AUTOMATIC_DISCOVERY_RANGE' in environ:
        join += f" ROS_AUTOMATIC_DISCOVERY_RANGE={environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
    how = 'claimed' if 'domain' in _isolated else 'from ROS_DOMAIN_ID'
    return f'ROS domain {domain} ({how}); to join the run, start the other tool with {join}'
