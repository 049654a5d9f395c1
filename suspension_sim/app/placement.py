"""
Where a real-time run's nodes go on the machine's cores, as ``realtime.*`` parameters.

The loop (the plant, and in the composed mode the road and the built-in controller, which
share its process) runs at SCHED_FIFO pinned to one core, the last this process may use;
the recorder (at normal priority) and the road node (at SCHED_BATCH: it works 1 s ahead)
run off that core, so they never take it from the loop, and the recorder keeps up on the
others through the data topics' keep-last depth (``topics.DATA_QOS``, 5 s of states). A
separate controller process stays at SCHED_FIFO one priority below the plant's loop,
unpinned (it is the user's node: the loop must preempt it, not the other way round). With
a single core nothing is pinned. What each node was granted or refused, it publishes in its
``realtime_setup`` event.
"""

from __future__ import annotations

import os
from typing import Any, Iterable

from suspension_msgs_py.ros.realtime import RealtimeSettings

LOOP_PRIORITY = RealtimeSettings().priority


def loop_cpu(cpus: Iterable[int] | None = None) -> int:
    """Return the core for the loop: the last of ``cpus`` (default: this process's), or -1."""
    allowed = sorted(os.sched_getaffinity(0) if cpus is None else cpus)
    return allowed[-1] if len(allowed) > 1 else -1


def realtime_parameters(composed: bool, cpus: Iterable[int] | None = None
                        ) -> dict[str, dict[str, Any]]:
    """Return the ``realtime.*`` parameters by node name for a real-time run."""
    cpu = loop_cpu(cpus)
    off_core = {'realtime.enabled': True, 'realtime.gc': False, 'realtime.mlock': False,
                'realtime.priority': 0, 'realtime.batch': False, 'realtime.avoid_cpu': cpu}
    placed = {'plant': {'realtime.enabled': True, 'realtime.priority': LOOP_PRIORITY,
                        'realtime.cpu': cpu},
              # Normal priority: SCHED_BATCH wakes it later, and beside other work on a
              # busy machine it fell more than its queue behind (states lost).
              'recorder': dict(off_core)}
    if composed:
        # One process: the plant's measures are the process's; the others take none.
        placed['road'] = {'realtime.enabled': False}
        placed['controller'] = {'realtime.enabled': False}
    else:
        placed['road'] = {**off_core, 'realtime.batch': True}
        placed['controller'] = {'realtime.enabled': True,
                                'realtime.priority': LOOP_PRIORITY - 1}
    return placed
