"""
ROS domain ids that no other run of the project's tests or benchmarks here holds.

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
