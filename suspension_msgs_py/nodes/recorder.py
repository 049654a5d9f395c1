"""
Recorder node: the graph's topics, as received (CDR bytes), into a rosbag2 MCAP bag.

Every topic is subscribed raw with the QoS its publishers offer (``qos.TOPIC_QOS``:
reliable, deep queues), so nothing is lost in lockstep, and nothing is deserialized but
the header stamp. Times are sim time: ``log_time`` is the latest sim clock received (0
before the first), ``publish_time`` the message's own stamp. Started in a namespace
(``-r __ns:=/car1``) it records that car's topics (``/car1/suspension/state``) under their
names in the root namespace (``/suspension/state``): every bag reads, scores and replays
alike, whichever car it comes from (a player replays it into its own namespace). The
plant's ``step`` is a parameter: consecutive stamps of a stepped topic are one step apart.
Once every subscription has a publisher (and, with ``wait_for_event``, that event has been
recorded: the graph's ``controller_active`` naming an external controller) the node
announces ``recorder_ready`` on the events topic (a plant started with
``wait_for_recorders`` waits for it before step 0); it
ends by itself once the plant's ``finished`` event is recorded and the topics have been
quiet for a moment. SIGINT and
SIGTERM close the bag properly; a SIGKILL loses at most the chunk being filled. A full disk
(or a file-size limit) ends the node with one error line naming the bag and what it keeps
(every complete chunk; ``suspension bag repair`` finishes it) and exit status 1.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
import shutil
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from suspension_msgs_py import bag, timebase, topics
from suspension_msgs_py.bag.attachments import RUN_CONFIG, YAML_MEDIA_TYPE
from suspension_msgs_py.bag.writer import BagFullError
from suspension_msgs_py.ros import convert, qos, realtime_node
from suspension_msgs_py.ros.runner import EXIT_FAILED, REPAIR_WAIT, run_node, StartupError

#: Topics stamped once per plant step: consecutive stamps must be exactly one step apart
#: (the clock: evenly, see ``_check_step``).
STEPPED_TOPICS = (topics.STATE, topics.APPLIED_FORCE, topics.APPLIED_FORCES, topics.BODY_IMU,
                  topics.CLOCK)
CHECK_PERIOD = 0.05     # s wall between two looks at the matches and the end
READY_SETTLE = 0.1      # s wall every subscription must stay matched before 'recorder_ready'
FINISH_GRACE = 0.5      # s wall without messages after the plant's 'finished' before the end
#: s wall after 'finished' to wait for a topic's missing last samples: a sample lost on the
#: way holds back the later ones of its topic (reliable, in order) until the writer's next
#: heartbeat (Fast DDS: every 3 s) brings the repair.
TAIL_WAIT = 7.0
FLUSH_PERIOD = 1.0      # s wall: a chunk older than this goes to disk even if not full
GAPS_KEPT = 20          # gaps listed per topic in the summary (all are counted)


def _param(description: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True)


class RecorderNode(Node):
    """Records the graph's topics into a bag; reports counts and gaps in ``summary``."""

    # Its events (realtime_setup, recorder_summary) reach a reader that matched late, or lost
    # a sample, only while this writer lives: it waits for their acknowledgements.
    FLUSH_ON_EXIT = True
    FLUSH_TIMEOUT = REPAIR_WAIT

    def __init__(self, **kwargs) -> None:
        super().__init__('recorder', **kwargs)
        self.done = False
        self.exit_status = 0
        self.summary: dict | None = None
        self.writer: bag.BagWriter | None = None
        declare = self.declare_parameter
        declare('bag', '', _param('output bag directory (required; must not exist yet)'))
        declare('topics', list(topics.TOPIC_TYPES),
                _param('topics to record (default: every topic of the graph but the '
                       "sensors node's)"))
        declare('step', 0.0, _param("the plant's step, s (plant.yaml's step; required): "
                                    'consecutive stamps of a stepped topic are one step '
                                    'apart'))
        declare('chunk_size', bag.DEFAULT_CHUNK_SIZE,
                _param('uncompressed bytes per MCAP chunk: the most a kill can lose'))
        declare('wait_for_event', '',
                _param("an event kind to record before 'recorder_ready' ('' = none; the graph: "
                       "'controller_active', so that the bag names an external controller)"))
        declare('run_config', '', _param("the run's configuration (a YAML file), attached to "
                                         "the bag so that it stands alone ('' = none)"))
        # Real time: kept off the loop's core (suspension_sim/app/placement.py).
        realtime_node.declare(self, enabled=False)
        get = self.get_parameter
        try:
            hygiene = realtime_node.settings(self)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        path = str(get('bag').value).strip()
        if not path:
            raise StartupError('bag: required (a directory that does not exist yet)')
        # Contract names; one spelt as in a bag (/suspension/state) means the same.
        names = list(dict.fromkeys(name.lstrip('/') for name in get('topics').value or []))
        # Any model's topics (the half car's forces too): the graph names those it runs.
        unknown = [name for name in names if name not in topics.RECORDABLE_TOPIC_TYPES]
        if unknown or not names:
            raise StartupError(f'topics: must be some of '
                               f'{", ".join(topics.RECORDABLE_TOPIC_TYPES)} '
                               f'(got {unknown or names!r})')
        run_config = self._read_run_config(str(get('run_config').value).strip())
        self.awaited_event = str(get('wait_for_event').value).strip()
        if self.awaited_event and topics.EVENTS not in names:
            raise StartupError(f'wait_for_event: {self.awaited_event!r} comes on '
                               f'{topics.EVENTS}, which is not among the topics recorded')
        chunk_size = int(get('chunk_size').value)
        if chunk_size < 1:
            raise StartupError(f'chunk_size: must be positive (got {chunk_size})')
        step = float(get('step').value)
        if not 0.0 < step < 1.0:
            raise StartupError(f"step: required, the plant's step in s (got {step!r})")
        self.step_ns = timebase.seconds_to_ns(step)

        self.topic_names = names
        self.sim_ns = 0                     # the latest clock: every message's log time
        self.last_stamp: dict[str, int] = {}
        # Per stepped topic: (stamp before, stamp after) of each gap; None before the first.
        self.gaps: dict[str, list[tuple[int | None, int]]] = {n: [] for n in STEPPED_TOPICS
                                                              if n in names}
        self.gap_counts = {n: 0 for n in self.gaps}
        self.repeats = {n: 0 for n in self.gaps}
        self.clock_period: int | None = None
        self.finished: dict | None = None   # the plant's 'finished' event, once recorded
        self.finished_at = 0.0              # s wall when it was
        self.ready_sent = False
        self.awaited_recorded = not self.awaited_event
        self.matched_since: float | None = None
        self.last_message_at = self.chunk_started_at = time.monotonic()
        try:
            self.writer = bag.BagWriter(path, chunk_size=chunk_size)
            for name in names:
                self.writer.add_topic(topics.absolute(name), topics.RECORDABLE_TOPIC_TYPES[name],
                                      bag.qos_profiles_yaml(
                                          [qos.offered_qos(qos.TOPIC_QOS[name])]))
            if run_config is not None:
                self.writer.add_attachment(RUN_CONFIG, run_config, YAML_MEDIA_TYPE)
        except bag.BagError as exc:
            if self.writer is not None:
                # Created here a moment ago and holding nothing: leave no half bag behind.
                self.writer.close()
                shutil.rmtree(self.writer.path, ignore_errors=True)
            raise StartupError(f'bag: {exc}') from None
        self.subscriptions_by_topic = {
            name: self.create_subscription(
                convert.message_class(topics.RECORDABLE_TOPIC_TYPES[name]), name,
                partial(self._on_message, name), qos.TOPIC_QOS[name], raw=True)
            for name in names}
        self.events_pub = self.create_publisher(DiagnosticArray, topics.EVENTS,
                                                qos.EVENTS_QOS)
        # Steady clock: with use_sim_time the node's clock stops with /clock, and the end
        # comes after the last one.
        self.create_timer(CHECK_PERIOD, self._on_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'recording {len(names)} topics into {self.writer.mcap_path}')
        if hygiene.enabled:
            realtime_node.setup(self, self.events_pub, hygiene, 'recorder')

    @staticmethod
    def _read_run_config(path: str) -> bytes | None:
        if not path:
            return None
        try:
            return Path(path).read_bytes()
        except OSError as exc:
            raise StartupError(f'run_config: {path}: cannot read ({exc.strerror})') from None

    # -- messages --------------------------------------------------------------------------
    def _on_message(self, topic: str, data: bytes) -> None:
        if self.writer is None or self.writer.closed:
            return
        stamp = bag.cdr_stamp_ns(data)
        if topic == topics.CLOCK:
            self.sim_ns = stamp
        try:
            self.writer.write(topics.absolute(topic), data, self.sim_ns, stamp)
        except BagFullError as exc:
            return self._full(exc)
        self.last_message_at = time.monotonic()
        if topic in self.gaps:
            self._check_step(topic, stamp)
        elif topic == topics.EVENTS and self.finished is None:
            # Events are rare: decoding them costs nothing.
            for event in convert.event_from_msg(deserialize_message(data, DiagnosticArray)):
                if event['node'] == 'plant' and event['kind'] == 'finished':
                    self.finished = event
                    self.finished_at = time.monotonic()
                if event['kind'] == self.awaited_event:
                    self.awaited_recorded = True

    def _check_step(self, topic: str, stamp: int) -> None:
        last = self.last_stamp.get(topic)
        if last == stamp:
            self.repeats[topic] += 1        # sample 0 re-offered while the plant waits
            return
        if last is None:
            gap = stamp != 0
        elif topic == topics.CLOCK:
            # The plant may publish its clock every few steps, and its last one sooner: only
            # an interval longer than the first one (or going back) is a loss.
            period = self.clock_period = self.clock_period or stamp - last
            gap = not 0 < stamp - last <= period
        else:
            gap = stamp - last != self.step_ns
        if gap:
            self.gap_counts[topic] += 1
            if len(self.gaps[topic]) < GAPS_KEPT:
                self.gaps[topic].append((last, stamp))
        self.last_stamp[topic] = stamp

    # -- readiness and the end -------------------------------------------------------------
    def _on_timer(self) -> None:
        now = time.monotonic()
        if not self.ready_sent:
            if self.awaited_recorded and all(s.get_publisher_count() >= 1
                                             for s in self.subscriptions_by_topic.values()):
                # Matched on this side first; a moment lets the publishers match too. (The
                # events topic always has one publisher: this node's own.)
                self.matched_since = self.matched_since or now
                if now - self.matched_since >= READY_SETTLE:
                    self._event('recorder_ready', 'ok', bag=str(self.writer.path),
                                topics=len(self.topic_names))
                    self.ready_sent = True
            else:
                self.matched_since = None
        if self.writer.closed:
            return
        if self.writer.pending == 0:
            self.chunk_started_at = now
        elif now - self.chunk_started_at >= FLUSH_PERIOD:
            # Slow topics (events, a paused plant) would otherwise keep minutes in memory.
            try:
                self.writer.flush()
            except BagFullError as exc:
                return self._full(exc)
            self.chunk_started_at = now
        if self.finished is not None and not self.done \
                and now - self.last_message_at >= FINISH_GRACE \
                and (not self._missing_tail() or now - self.finished_at >= TAIL_WAIT):
            self.close()
            self.done = True

    def _full(self, exc: BagFullError) -> None:
        """Say in one line that the disk is full; end the node with status 1."""
        self.get_logger().error(str(exc))
        self.done = True
        self.exit_status = EXIT_FAILED

    def _event(self, kind: str, level: str, **details) -> None:
        self.events_pub.publish(convert.event_msg(self.sim_ns, 'recorder', kind, level,
                                                  details))

    def _missing_tail(self) -> dict[str, int]:
        """Count the steps missing after each stepped topic's last stamp (plant finished)."""
        if self.finished is None or 'steps' not in self.finished:
            return {}
        steps = int(self.finished['steps'])
        missing = {}
        for topic in self.gaps:
            applied = topic in (topics.APPLIED_FORCE, topics.APPLIED_FORCES)
            last_step = steps - 1 if applied else steps
            last = self.last_stamp.get(topic)
            count = last_step + 1 if last is None else last_step - last // self.step_ns
            if count > 0:
                missing[topic] = count
        return missing

    def close(self) -> None:
        """Finish the bag (summary, metadata.yaml) and set ``summary``; idempotent."""
        if self.writer is None or self.writer.closed:
            return
        try:
            self.writer.close()
        except BagFullError as exc:
            return self._full(exc)
        counts = {name.lstrip('/'): count for name, count in self.writer.counts().items()}
        missing = self._missing_tail()
        self.summary = {
            'bag': str(self.writer.path), 'messages': self.writer.message_count,
            'counts': counts, 'gaps': dict(self.gaps), 'gap_counts': dict(self.gap_counts),
            'repeats': dict(self.repeats), 'missing_tail': missing,
            'finished': self.finished is not None, 'last_clock_ns': self.sim_ns,
        }
        gaps = sum(self.gap_counts.values())
        text = (f'recorder_summary bag={self.writer.path} messages={self.writer.message_count} '
                + ' '.join(f'{name}={count}' for name, count in counts.items())
                + f' gaps={gaps} repeats={sum(self.repeats.values())}'
                + f' missing_tail={sum(missing.values())}')
        if gaps or missing:
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)
        try:
            self._event('recorder_summary', 'warn' if gaps or missing else 'ok',
                        bag=str(self.writer.path), messages=self.writer.message_count,
                        gaps=gaps, missing_tail=sum(missing.values()))
        except Exception:   # noqa: BLE001 - the context may be shutting down; the log has it
            pass

    def destroy_node(self) -> None:
        # Signals end the spin loop and land here: the bag is finished, never left open.
        try:
            self.close()
        finally:
            super().destroy_node()


def main(args=None) -> int:
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    sys.exit(main())
