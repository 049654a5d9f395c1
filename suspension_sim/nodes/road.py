"""
Road node: publishes the scenario's road, ahead of the plant, in chunks on its grid.

The plant needs the road at every RK4 stage instant of a step (its road grid). This node
keeps ``lead_chunks`` chunks of ``chunk_steps`` steps published ahead of the plant's
/clock, in lockstep and in real time alike (a timer tops up; /clock says where the plant
is). Chunks are evaluated with the same function as ``suspension simulate``.

The ``model`` parameter picks the vehicle model whose road tracks the chunks carry, one
joint per track: the quarter car's one ``road``; the half car's ``front`` and ``rear``, the
rear the front delayed by the wheelbase over the scenario's speed
(:mod:`suspension_sim.models.tracks`), evaluated as ``suspension simulate --model`` does.
"""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from suspension_msgs_py import road_layout, timebase, topics
from suspension_msgs_py.config import config_dir, ConfigError
from suspension_msgs_py.ros import convert, qos, realtime_node
from suspension_msgs_py.ros.runner import REPAIR_WAIT, run_node, StartupError
from suspension_msgs_py.timebase import grid_interval, step_grid
from suspension_sim.models.registry import load_model_params, model_class, model_names
from suspension_sim.models.tracks import track_delays, track_road
from suspension_sim.params import load_plant
from suspension_sim.plant import QuarterCarModel
from suspension_sim.roads import road_on_grid
from suspension_sim.scenario import load_scenario
from trajectory_msgs.msg import JointTrajectory

TOP_UP_PERIOD = 0.02  # s wall
#: The quarter car's one road track (its model's ``TRACKS``), the chunks' only joint name.
TRACKS = (QuarterCarModel.TRACKS[0].name,)


def chunk_of(roads, first: int, count: int, interval: float) -> tuple[tuple, tuple]:
    """
    Return every track's heights and velocities at grid indices ``first .. first+count-1``.

    By the formulas and at the instants of the in-process runner's road table
    (:func:`~suspension_sim.roads.road_table`): ``i * interval`` as float arrays.
    """
    times = np.arange(first, first + count, dtype=float) * interval  # whole numbers: exact
    tables = [road.evaluate(times) for road in roads]
    return (tuple(heights.tolist() for heights, _ in tables),
            tuple(velocities.tolist() for _, velocities in tables))


class RoadNode(Node):
    """Publishes /road chunks ahead of the plant; ends when the plant reports 'finished'."""

    # Its realtime_setup event (transient-local) reaches a reader that matched late, the
    # graph's monitor say, only while this writer lives: it waits for their acknowledgements.
    FLUSH_ON_EXIT = True
    FLUSH_TIMEOUT = REPAIR_WAIT

    def __init__(self, **kwargs) -> None:
        super().__init__('road', **kwargs)
        self.done = False
        ro = {'read_only': True}
        self.declare_parameter('model', QuarterCarModel.NAME, ParameterDescriptor(
            description=f'vehicle model: one of {", ".join(model_names())}', **ro))
        self.declare_parameter('scenario', 'bump', ParameterDescriptor(
            description='scenario name or YAML path', **ro))
        self.declare_parameter('config_dir', '', ParameterDescriptor(
            description="configuration directory ('' = default lookup)", **ro))
        self.declare_parameter('duration', 0.0, ParameterDescriptor(
            description="sim time to cover, s (0 = the scenario's duration)", **ro))
        self.declare_parameter('chunk_steps', topics.ROAD_CHUNK_STEPS, ParameterDescriptor(
            description='plant steps per road message (>= 1)', **ro))
        self.declare_parameter('lead_chunks', topics.ROAD_LEAD_CHUNKS, ParameterDescriptor(
            description='chunks kept published ahead of the plant (1..16)', **ro))
        # Real time: kept off the loop's core at SCHED_BATCH (suspension_sim/app/placement.py).
        realtime_node.declare(self, enabled=False)
        get = self.get_parameter
        self.chunk_steps = int(get('chunk_steps').value)
        self.lead_chunks = int(get('lead_chunks').value)
        if self.chunk_steps < 1:
            raise StartupError(f'chunk_steps: must be at least 1 (got {self.chunk_steps})')
        if not 1 <= self.lead_chunks <= qos.ROAD_QOS.depth:
            raise StartupError(f'lead_chunks: must be in 1..{qos.ROAD_QOS.depth} '
                               f'(got {self.lead_chunks})')
        try:
            directory = config_dir(get('config_dir').value or None)
            model = model_class(get('model').value)
            self.scenario = load_scenario(get('scenario').value, directory)
            if model is QuarterCarModel:
                plant = load_plant(directory / 'plant.yaml')
                self.tracks, self.roads = TRACKS, None
            else:
                plant = load_model_params(model.NAME, directory / model.CONFIG)
                delays = track_delays(model, plant, self.scenario.vehicle_speed)
                self.tracks = tuple(track.name for track in model.TRACKS)
                self.roads = [track_road(self.scenario.road, d) for d in delays]
            hygiene = realtime_node.settings(self)
        except (ConfigError, ValueError) as exc:
            raise StartupError(str(exc)) from None
        duration = float(get('duration').value) or self.scenario.duration
        self.substeps = plant.substeps
        self.step_ns = timebase.seconds_to_ns(plant.step)
        self.grid_ns = self.step_ns // (2 * plant.substeps)
        self.interval = grid_interval(plant.step, plant.substeps)
        self.total_steps = int(round(duration / plant.step))
        self.next_step = 0          # first step not yet published
        self.plant_step = 0
        self.publisher = self.create_publisher(JointTrajectory, topics.ROAD, qos.ROAD_QOS)
        self.create_subscription(Clock, topics.CLOCK, self._on_clock, qos.CLOCK_QOS)
        self.create_subscription(DiagnosticArray, topics.EVENTS, self._on_event,
                                 qos.EVENTS_QOS)
        self.create_timer(TOP_UP_PERIOD, self._top_up)
        if hygiene.enabled:
            # Only then: a lockstep run's events stay as they were.
            self.events_pub = self.create_publisher(DiagnosticArray, topics.EVENTS,
                                                    qos.EVENTS_QOS)
            realtime_node.setup(self, self.events_pub, hygiene, 'road')
        self._top_up()

    def _on_clock(self, msg: Clock) -> None:
        self.plant_step = convert.stamp_ns(msg.clock) // self.step_ns
        if self.next_step - self.plant_step < (self.lead_chunks - 1) * self.chunk_steps:
            self._top_up()

    def _on_event(self, msg: DiagnosticArray) -> None:
        if any(e['node'] == 'plant' and e['kind'] == 'finished'
               for e in convert.event_from_msg(msg)):
            self.done = True

    def _top_up(self) -> None:
        horizon = min(self.plant_step + self.lead_chunks * self.chunk_steps, self.total_steps)
        while self.next_step < horizon:
            steps = min(self.chunk_steps, self.total_steps - self.next_step)
            first = step_grid(self.next_step, self.substeps)[0]
            count = 2 * self.substeps * steps + 1
            if self.roads is None:
                heights, velocities = road_on_grid(self.scenario.road, first, count,
                                                   self.interval)
                heights, velocities = (heights,), (velocities,)
            else:
                heights, velocities = chunk_of(self.roads, first, count, self.interval)
            # The bytes as rmw serializes the message: rclpy's 500 point objects per chunk
            # cost about 100 times more (suspension_msgs_py/road_layout.py).
            self.publisher.publish(road_layout.encode_road(first, self.grid_ns, self.tracks,
                                                           heights, velocities))
            self.next_step += steps


def main(args=None) -> int:
    return run_node(RoadNode, args)


if __name__ == '__main__':
    sys.exit(main())
