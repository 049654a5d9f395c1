"""
The graph supervisor's own node: it keeps the plant's states and all events.

The states arrive serialized and are decoded in batches of :data:`DECODE_BATCH` into the
arrays of the state channels: about 100 bytes a step instead of a Python bytes object of
several hundred. (They are still kept, one sample per step, for the scores at the end.)
"""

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

DECODE_BATCH = 5000     # states decoded at once: a few ms, every 5 s of sim time at 1 kHz


class Monitor:
    """A node of this process keeping the plant's states (decoded in batches) and all events."""

    def __init__(self, context: Context, namespace: str = '',
                 channels: tuple[str, ...] = topics.STATE_CHANNELS) -> None:
        # The state's channels: the quarter car's, or the model's the plant runs.
        self.channels = tuple(channels)
        # In the run's namespace: it hears that car's topics only.
        self.node = rclpy.create_node('graph_monitor', context=context, namespace=namespace)
        self.raw_states: list[bytes] = []       # received, not decoded yet
        self.count = 0                          # every state received
        self._batches: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
        self._kept_raw: list[bytes] = []        # batches that did not decode: decoded at the end
        self._last: bytes | None = None
        self.first_at: float | None = None
        self.last_at: float | None = None
        self.events: list[dict] = []
        # Raw: the callback only stores bytes, so this process keeps up with the plant and
        # takes as little CPU as possible from the lockstep loop.
        self.node.create_subscription(JointState, topics.STATE, self._on_state,
                                      qos.DATA_QOS, raw=True)
        self.events_sub = self.node.create_subscription(DiagnosticArray, topics.EVENTS,
                                                        self._on_event, qos.EVENTS_QOS)

    def _on_state(self, data: bytes) -> None:
        now = time.monotonic()
        if self.first_at is None:
            self.first_at = now
        self.last_at = now
        self.raw_states.append(data)
        self._last = data
        self.count += 1
        if len(self.raw_states) >= DECODE_BATCH:
            self._decode_batch()

    def _decode_batch(self) -> None:
        batch, self.raw_states = self.raw_states, []
        try:
            t_ns, channels = decode_states(batch)
            self._batches.append((t_ns, {name: channels[name] for name in self.channels}))
        except (ValueError, KeyError):
            # A foreign message: decoded again at the end, where it is refused as before.
            self._kept_raw.extend(batch)

    def _on_event(self, msg: DiagnosticArray) -> None:
        self.events.extend(convert.event_from_msg(msg))

    def take_events(self) -> None:
        """
        Take the events received but not handed to their callback yet: before the end.

        A node's last events can arrive just before it exits, behind states still queued in
        the executor; once the nodes are gone the executor is not spun again.
        """
        sub = self.events_sub
        with sub.handle:
            while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                self._on_event(taken[0])

    def latest_ns(self) -> int | None:
        if self._last is None:
            return None
        return convert.stamp_ns(deserialize_message(self._last, JointState).header.stamp)

    def event(self, kind: str, node: str = 'plant') -> dict | None:
        return next((e for e in self.events if e['kind'] == kind and e['node'] == node), None)

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Channels by name and ``t`` (s), one sample per stamp (sample 0 may come twice)."""
        if not self.count:
            arrays = {name: np.empty(0) for name in self.channels}
            arrays['t'] = np.empty(0)
            return arrays
        parts = list(self._batches)
        rest = self._kept_raw + self.raw_states
        if rest:
            t_rest, channels = decode_states(rest)
            parts.append((t_rest, {name: channels[name] for name in self.channels}))
        t_ns = np.concatenate([t for t, _ in parts])
        stamps, first = np.unique(t_ns, return_index=True)   # sorted; the first of each
        arrays = {name: np.concatenate([c[name] for _, c in parts])[first]
                  for name in self.channels}
        arrays['t'] = stamps / timebase.NS_PER_S
        return arrays
