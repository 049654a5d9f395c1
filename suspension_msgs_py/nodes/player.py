"""
Player node: replays a bag's topics, timed by their stamps or in lockstep with a live plant.

``mode: timed`` publishes each message when the replayed sim time reaches its publish
stamp, the sim time running at ``rate`` times the wall clock, and publishes /clock. ``mode:
lockstep`` follows a live plant instead: a message goes out once its stamp is at most
``lead`` seconds of sim time ahead of the plant's /clock, as fast as the plant consumes;
with ``topics: ['/road']`` a recorded road drives a live plant and a different controller,
so two controllers meet exactly the same road. The bag is only read, never modified; a road
recorded in the older ``sensor_msgs/JointState`` layout is replayed in today's
(:func:`suspension_msgs_py.road_layout.upgrade_road`), the same numbers. The bag is read
chunk by chunk, twice (:class:`~suspension_msgs_py.bag.replay.ReplayQueue`): the replay
holds only the messages read ahead of their publish time, whatever the bag's length.

A bag holds the contract's topics under their names in the root namespace
(``/suspension/state``, see the recorder); the player publishes each on its relative name
(``suspension/state``), so that started in a namespace (``-r __ns:=/car2``) it replays
into that namespace (``/car2/suspension/state``), and in the root one on the bag's names.
Its sim clock is the namespace's (``clock``) too.

Flow control: in lockstep the replay pauses every ``FLOW_BATCH`` messages until the
subscribers have acknowledged them (the plant paces the run anyway). A timed replay never
waits for acknowledgements: across processes they come only with the writer's periodic
heartbeats (seconds apart), and waiting for them held a 1 kHz replay to about 70
messages/s. The rate is its promise; the topics' reliable history (``DATA_QOS``: 5000
messages) is the slack a slow subscriber has, and a recorder that still falls behind shows
the missing samples in ``bag info`` and ``score``.
"""

from __future__ import annotations

import math
import sys
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from suspension_msgs_py import road_layout, timebase, topics
from suspension_msgs_py.bag import BagError, BagReader
from suspension_msgs_py.bag.replay import ReplayQueue
from suspension_msgs_py.ros import convert, qos
from suspension_msgs_py.ros.runner import run_node, StartupError

MODES = ('timed', 'lockstep')
TICK = 0.002           # s wall between publishing rounds
FLOW_BATCH = 200       # lockstep: messages out before checking the subscribers caught up
CLOCK_PERIOD_NS = 10_000_000   # /clock every 10 ms of replayed sim time (timed mode)


ROAD_IN_BAG = topics.absolute(topics.ROAD)


def replayed_type(topic: str, type_name: str) -> str:
    """Return the type ``topic`` is replayed as: a road of the older layout as today's."""
    if topic == ROAD_IN_BAG and type_name == road_layout.LEGACY_ROAD_TYPE:
        return road_layout.ROAD_TYPE
    return type_name


def replayed_data(topic: str, type_name: str, data: bytes) -> bytes:
    """Return a message as replayed: a road chunk of the older layout in today's."""
    if topic == ROAD_IN_BAG:
        return road_layout.upgrade_road(data, type_name)
    return data


class PlayerNode(Node):
    """Replays a bag; ends when everything selected has been published."""

    FLUSH_ON_EXIT = True    # the road's last chunks must reach the plant
    # s: a timed replay does not wait for its subscribers while it plays, so at the end
    # they may be thousands of messages behind; they get them before the player exits.
    FLUSH_TIMEOUT = 30.0

    def __init__(self, **kwargs) -> None:
        super().__init__('player', **kwargs)
        self.done = False
        ro = {'read_only': True}
        self.declare_parameter('bag', '', ParameterDescriptor(
            description='bag directory (or .mcap file) to replay', **ro))
        self.declare_parameter('topics', [''], ParameterDescriptor(
            description="topics to replay ([''] = every topic of the bag)", **ro))
        self.declare_parameter('mode', 'timed', ParameterDescriptor(
            description='timed (recorded timing x rate) or lockstep (follow a live /clock)',
            **ro))
        self.declare_parameter('rate', 1.0, ParameterDescriptor(
            description='timed mode: sim seconds replayed per wall second (> 0)', **ro))
        self.declare_parameter('lead', 1.0, ParameterDescriptor(
            description='lockstep: sim seconds published ahead of the live /clock (> 0)', **ro))
        self.declare_parameter('wait_for_subscribers', 1, ParameterDescriptor(
            description='subscribers each replayed topic needs before the replay starts',
            **ro))
        self.declare_parameter('startup_timeout', 10.0, ParameterDescriptor(
            description='s of wall time to wait for them before starting anyway', **ro))
        get = self.get_parameter
        self.mode = get('mode').value
        self.rate = float(get('rate').value)
        self.lead_ns = timebase.seconds_to_ns(float(get('lead').value))
        if self.mode not in MODES:
            raise StartupError(f"mode: must be one of {', '.join(MODES)} (got {self.mode!r})")
        if not (math.isfinite(self.rate) and self.rate > 0.0):
            raise StartupError(f'rate: must be a positive number (got {self.rate!r})')
        if self.lead_ns <= 0:
            raise StartupError(f"lead: must be positive (got {get('lead').value!r})")
        path = get('bag').value
        if not path:
            raise StartupError('bag: required (the bag directory to replay)')
        # A bag's names are absolute: 'road' names the same topic as '/road'.
        wanted = ['/' + t.lstrip('/') for t in get('topics').value if t]
        bag_clock = topics.absolute(topics.CLOCK)
        try:
            reader = BagReader(path)
            available = reader.topics()
            missing = sorted(set(wanted) - set(available))
            if missing:
                raise StartupError(f'{path}: no topic {missing[0]} in the bag (it has '
                                   f'{", ".join(sorted(available))})')
            selected = wanted or sorted(available)
            if self.mode == 'lockstep' or bag_clock in selected:
                # Sim time comes from the live plant (lockstep) or from this player.
                selected = [t for t in selected if t != bag_clock]
            # Read chunk by chunk, twice (ReplayQueue): nothing kept per message of the bag.
            self.queue = ReplayQueue(
                reader, selected, lambda topic, data: replayed_data(topic, available[topic],
                                                                    data))
        except BagError as exc:
            raise StartupError(str(exc)) from None
        except ValueError as exc:       # a road chunk of the older layout that is not one
            raise StartupError(f'{path}: {exc}') from None
        try:
            self.publishers_by_topic = {
                name: self.create_publisher(
                    convert.message_class(replayed_type(name, available[name])),
                    name.lstrip('/'), qos.TOPIC_QOS.get(name.lstrip('/'), qos.DATA_QOS))
                for name in selected}
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.wait_for_subscribers = int(get('wait_for_subscribers').value)
        self.startup_deadline = time.monotonic() + float(get('startup_timeout').value)
        self.started = False
        self.next = 0
        self.unchecked = 0
        self.live_clock_ns: int | None = None
        if self.mode == 'lockstep':
            self.create_subscription(Clock, topics.CLOCK, self._on_clock, qos.CLOCK_QOS)
        else:
            self.clock_pub = self.create_publisher(Clock, topics.CLOCK, qos.CLOCK_QOS)
            self.start_ns = self.queue.first_ns
            self.last_clock_ns: int | None = None
            self.started_at: float | None = None
        self.create_timer(TICK, self._tick)
        self.get_logger().info(f'{self.mode} replay of {len(self.queue)} messages on '
                               f'{", ".join(selected)} from {path}')

    def _ready(self) -> bool:
        """
        Tell whether every replayed topic has its subscribers, so replay may start.

        A volatile topic would lose what is published before they are matched.
        """
        if not self.started:
            counts = {t: p.get_subscription_count() for t, p in self.publishers_by_topic.items()}
            if all(n >= self.wait_for_subscribers for n in counts.values()):
                self.started = True
            elif time.monotonic() > self.startup_deadline:
                self.get_logger().warning(f'starting without all subscribers: {counts}')
                self.started = True
        return self.started

    def _on_clock(self, msg: Clock) -> None:
        self.live_clock_ns = convert.stamp_ns(msg.clock)
        if self._ready():
            self._publish_until(self.live_clock_ns + self.lead_ns)

    def _tick(self) -> None:
        if self.done or not self._ready():
            return
        if self.mode == 'lockstep':
            # Before the plant's first /clock, offer the start of the replay.
            horizon = (self.live_clock_ns or 0) + self.lead_ns
        else:
            now = time.monotonic()
            if self.started_at is None:
                self.started_at = now
            horizon = self.start_ns + int((now - self.started_at) * self.rate * 1e9)
            if self.last_clock_ns is None or horizon - self.last_clock_ns >= CLOCK_PERIOD_NS:
                self.clock_pub.publish(convert.clock_msg(max(horizon, 0)))
                self.last_clock_ns = horizon
        self._publish_until(horizon)

    def _caught_up(self) -> bool:
        """Return True when every subscriber has acknowledged everything published so far."""
        now = Duration(nanoseconds=0)
        return all(p.wait_for_all_acked(now) for p in self.publishers_by_topic.values())

    def _publish_until(self, horizon_ns: int) -> None:
        # Lockstep flow control: the history is keep-last, so a replay that outran a slow
        # subscriber by more than its depth would drop messages; pause until it caught up.
        queue = self.queue
        paced = self.mode == 'lockstep'
        while (following := queue.peek()) is not None and following[0] <= horizon_ns:
            if paced and self.unchecked >= FLOW_BATCH:
                if not self._caught_up():
                    return
                self.unchecked = 0
            _, _, topic, data = queue.pop()
            self.publishers_by_topic[topic].publish(data)
            self.next += 1
            self.unchecked += 1
        if self.next == len(queue) and not self.done:
            self.get_logger().info(f'replayed {len(queue)} messages')
            self.done = True


def main(args=None) -> int:
    return run_node(PlayerNode, args)


if __name__ == '__main__':
    sys.exit(main())
