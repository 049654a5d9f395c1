"""
The graph supervisor's own node: it hears the plant's states and keeps the events.

The states arrive serialized and are decoded in batches of :data:`DECODE_BATCH`. Kept
(``keep_states``, what a caller comparing channels asks for), they go into the arrays of
the state channels, about 100 bytes a step. Otherwise each batch is folded into what the
run's report needs (:class:`StateSummary`: the basic scores over the scoring window,
the coverage, the first non-finite sample) and dropped: nothing is kept per step. Of the
events a node sends every simulated second (:data:`PERIODIC`: the real-time plant's
``realtime_stats``) only the latest of each node is kept, in the place of its first; the
bag has every one.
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
from suspension_sim.evaluation.bag_stream import StampGaps
from suspension_sim.evaluation.nonfinite import first_non_finite
from suspension_sim.evaluation.scores import window_mask
from suspension_sim.evaluation.streaming import BasicScores

DECODE_BATCH = 5000     # states decoded at once: a few ms, every 5 s of sim time at 1 kHz
#: Events a node sends every simulated second: only the latest of each node is kept.
PERIODIC = ('realtime_stats',)


class StateSummary:
    """
    What the report of a run needs from its states, folded in batch by batch.

    The basic scores over ``window`` (s, s), accumulated
    (:class:`~suspension_sim.evaluation.streaming.BasicScores`, equal to those of the whole
    record to the rounding of compensated sums); the stamps' coverage; the first
    non-finite sample and the one before it (two samples, for ``diagnose``). Each stamp is
    counted once: a stamp not after the last one counted (sample 0 offered again) is
    dropped, as ``state_arrays`` keeps the first of each.
    """

    def __init__(self, window: tuple[float, float], step_ns: int) -> None:
        self.window = window
        self.scores = BasicScores()
        self.inside = 0
        self.gaps = StampGaps(step_ns)
        self.last_ns: int | None = None
        self.last_sample: dict[str, float] | None = None
        self.non_finite: tuple[np.ndarray, dict[str, np.ndarray]] | None = None

    @property
    def samples(self) -> int:
        """Distinct samples folded in."""
        return self.gaps.count

    def add(self, t_ns: np.ndarray, channels: dict[str, np.ndarray]) -> None:
        """Fold in a batch of states: stamps (ns) and channels, in arrival order."""
        stamps, first = np.unique(t_ns, return_index=True)
        if self.last_ns is not None:
            later = stamps > self.last_ns
            stamps, first = stamps[later], first[later]
        if not stamps.size:
            return
        channels = {name: values[first] for name, values in channels.items()}
        t = stamps / timebase.NS_PER_S
        if self.non_finite is None:
            self._look_for_non_finite(t, channels)
        inside = window_mask(t, self.window)
        if inside.any():
            self.scores.add(*(channels[name][inside] for name in
                              ('body_acceleration', 'deflection', 'tire_load')))
            self.inside += int(np.count_nonzero(inside))
        self.gaps.add(stamps)
        self.last_ns = int(stamps[-1])
        self.last_sample = {name: float(values[-1]) for name, values in channels.items()}

    def _look_for_non_finite(self, t: np.ndarray, channels: dict[str, np.ndarray]) -> None:
        found = first_non_finite(channels)
        if found is None:
            return
        index = found[0]
        if index == 0 and self.last_sample is None:
            self.non_finite = (t[:1], {name: v[:1] for name, v in channels.items()})
            return
        before = ({name: v[index - 1] for name, v in channels.items()} if index
                  else self.last_sample)
        t_before = t[index - 1] if index else self.last_ns / timebase.NS_PER_S
        self.non_finite = (np.array([t_before, t[index]]),
                           {name: np.array([before[name], v[index]])
                            for name, v in channels.items()})


class Monitor:
    """A node of this process hearing the plant's states (decoded in batches) and the events."""

    def __init__(self, context: Context, namespace: str = '',
                 summary: StateSummary | None = None,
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
        self._periodic: dict[tuple[str, str], int] = {}     # (node, kind): its index
        # Given a summary, the states are folded into it; otherwise kept (state_arrays).
        self.summary = summary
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
            channels = {name: channels[name] for name in self.channels}
            if self.summary is not None:
                self.summary.add(t_ns, channels)
            else:
                self._batches.append((t_ns, channels))
        except (ValueError, KeyError):
            # A foreign message: decoded again at the end, where it is refused as before.
            self._kept_raw.extend(batch)

    def _on_event(self, msg: DiagnosticArray) -> None:
        for event in convert.event_from_msg(msg):
            if event['kind'] in PERIODIC:
                # One a second for as long as the run lasts: the latest of each node is
                # kept here (every one is in the bag), so the memory does not grow with it.
                key = (event['node'], event['kind'])
                index = self._periodic.get(key)
                if index is not None:
                    self.events[index] = event
                    continue
                self._periodic[key] = len(self.events)
            self.events.append(event)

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

    def finish_summary(self) -> StateSummary:
        """Fold in the states not decoded yet; return the summary (foreign ones raise)."""
        rest, self._kept_raw, self.raw_states = self._kept_raw + self.raw_states, [], []
        if rest:
            t_ns, channels = decode_states(rest)
            self.summary.add(t_ns, {name: channels[name] for name in self.channels})
        return self.summary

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
