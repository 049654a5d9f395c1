"""The graph supervisor's own node: it keeps the plant's states (serialized) and all events."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from suspension_msgs_py import timebase, topics
from suspension_msgs_py.cdr import decode_states
from suspension_msgs_py.ros import convert, qos


class Monitor:
    """A node of this process keeping the plant's states (serialized) and all events."""

    def __init__(self, context: Context) -> None:
        self.node = rclpy.create_node('graph_monitor', context=context)
        self.raw_states: list[bytes] = []
        self.first_at: float | None = None
        self.last_at: float | None = None
        self.events: list[dict] = []
        # Raw: the callback only stores bytes, so this process keeps up with the plant and
        # takes as little CPU as possible from the lockstep loop.
        self.node.create_subscription(JointState, topics.STATE, self._on_state,
                                      qos.DATA_QOS, raw=True)
        self.node.create_subscription(DiagnosticArray, topics.EVENTS, self._on_event,
                                      qos.EVENTS_QOS)

    def _on_state(self, data: bytes) -> None:
        now = time.monotonic()
        if self.first_at is None:
            self.first_at = now
        self.last_at = now
        self.raw_states.append(data)

    def _on_event(self, msg: DiagnosticArray) -> None:
        self.events.extend(convert.event_from_msg(msg))

    def latest_ns(self) -> int | None:
        if not self.raw_states:
            return None
        return convert.stamp_ns(deserialize_message(self.raw_states[-1], JointState).header.stamp)

    def event(self, kind: str, node: str = 'plant') -> dict | None:
        return next((e for e in self.events if e['kind'] == kind and e['node'] == node), None)

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Channels by name and ``t`` (s), one sample per stamp (sample 0 may come twice)."""
        if not self.raw_states:
            arrays = {name: np.empty(0) for name in topics.STATE_CHANNELS}
            arrays['t'] = np.empty(0)
            return arrays
        t_ns, channels = decode_states(self.raw_states)
        stamps, first = np.unique(t_ns, return_index=True)   # sorted; the first of each
        arrays = {name: channels[name][first] for name in topics.STATE_CHANNELS}
        arrays['t'] = stamps / timebase.NS_PER_S
        return arrays
