"""
Plant node: a vehicle model at a fixed 1 kHz step, publishing sim time and its state.

The ``model`` parameter picks a registered model (default the quarter car, whose messages
are the graph's of before); another model (the half car) has its own state channels, one
command per actuator and one road track per wheel (:mod:`suspension_sim.nodes.model_io`),
and steps through :class:`~suspension_sim.model_stepper.ModelStepper`, the arithmetic of
``suspension simulate --model``.

Lockstep (default): step k is integrated once the command answering sample k and the road
samples of step k have arrived, as fast as the loop allows; the trajectory equals
``suspension simulate``'s. Real time: a thread of its own on absolute deadlines
(:class:`~suspension_msgs_py.ros.deadline.DeadlineLoop`, at SCHED_FIFO above the executor's
thread) steps and publishes; the executor's callbacks only hand the commands over through a
single slot and the road and the rest through a lock-free inbox, so the loop never waits
for them; its clock starts at the controller's first answer to sample 0 (re-offered until
then, as in lockstep); a late command is held and counted as the controller's miss. In
both, a watchdog applies the passive force when no valid command arrives in time, reports
it on the events topic, and carries on. What to do when is
:class:`~suspension_sim.supervisor.PlantSupervisor`'s; this node declares the parameters,
converts the messages and publishes what the supervisor returns.
"""

from __future__ import annotations

from dataclasses import replace
import math
import sys
import time
from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from suspension_msgs_py import road_layout, topics
from suspension_msgs_py.config import config_dir, ConfigError, Fields
from suspension_msgs_py.ros import convert, qos, realtime_node
from suspension_msgs_py.ros.deadline import DeadlineLoop, Inbox, Slot, spinning
from suspension_msgs_py.ros.events import publish_event
from suspension_msgs_py.ros.realtime import (Outcome, raise_priority, RealtimeSettings,
                                             release_gc, shorten_gil_switch)
from suspension_msgs_py.ros.runner import EXIT_FAILED, EXIT_OK, run_node, StartupError
from suspension_sim.model_stepper import ModelStepper
from suspension_sim.models.registry import load_model_params, model_class, model_names
from suspension_sim.nodes.model_io import model_io
from suspension_sim.params import load_plant, parse_limits, PlantParams
from suspension_sim.plant import QuarterCarModel
from suspension_sim.scenario import load_scenario
from suspension_sim.stepper import PlantStepper
from suspension_sim.supervisor import Applied, Event, PlantSupervisor, Sample, SupervisorSettings
from trajectory_msgs.msg import JointTrajectory

WATCHDOG_PERIOD = 0.005     # s wall: how often the lockstep watchdog looks
GIL_SWITCH = 0.0001         # s: real time, the longest a woken loop waits for the GIL
PUBLISHERS_PERIOD = 0.5     # s wall: how often the publishers on the inputs are counted
DEFAULTS = SupervisorSettings()


def _param(description: str, read_only: bool = True) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=read_only)


class PlantNode(Node):
    """Vehicle-model plant; publishes /clock, state, body IMU, applied force and events."""

    FLUSH_ON_EXIT = True    # its 'finished' event and last states must reach everyone

    def __init__(self, **kwargs) -> None:
        super().__init__('plant', **kwargs)
        self._declare_parameters()
        get = self.get_parameter
        try:
            settings = SupervisorSettings(
                mode=get('mode').value,
                command_timeout=float(get('command_timeout').value),
                road_timeout=float(get('road_timeout').value),
                startup_timeout=float(get('startup_timeout').value),
                wait_for_subscribers=int(get('wait_for_subscribers').value),
                wait_for_recorders=int(get('wait_for_recorders').value),
                wait_for_controller_name=bool(get('wait_for_controller_name').value),
                clock_every=int(get('clock_every').value))
            hygiene = realtime_node.settings(self)
            directory = config_dir(get('config_dir').value or None)
            model = model_class(get('model').value)
            self.io = model_io(model)
            if model is QuarterCarModel:
                params = self._with_limits(load_plant(directory / 'plant.yaml'))
            else:
                params = load_model_params(model.NAME, directory / model.CONFIG)
            scenario = load_scenario(get('scenario').value, directory)
            mass = params.mass_schedule(get('mass').value or scenario.mass)
            duration = float(get('duration').value) or scenario.duration
            if not 0.0 < duration <= 1e6:
                raise ConfigError(f'duration: must be positive (got {duration!r})')
            self.stepper = (PlantStepper(params, mass, duration) if model is QuarterCarModel
                            else ModelStepper(model, params, mass, duration))
        except (ConfigError, ValueError) as exc:
            raise StartupError(str(exc)) from None

        self.state_pub = self.create_publisher(JointState, topics.STATE, qos.DATA_QOS)
        self.imu_pub = self.create_publisher(Imu, topics.BODY_IMU, qos.DATA_QOS)
        self.applied_pub = self.create_publisher(self.io.FORCE_TYPE, self.io.applied_topic,
                                                 qos.DATA_QOS)
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, qos.CLOCK_QOS)
        self.events_pub = self.create_publisher(DiagnosticArray, topics.EVENTS,
                                                qos.EVENTS_QOS)
        # Raw: the chunk's bytes are decoded at once (suspension_msgs_py/road_layout.py).
        self.road_sub = self.create_subscription(JointTrajectory, topics.ROAD, self._on_road,
                                                 qos.ROAD_QOS, raw=True)
        self.force_sub = self.create_subscription(self.io.FORCE_TYPE, self.io.force_topic,
                                                  self._on_force, qos.DATA_QOS)
        if settings.wait_for_recorders or settings.wait_for_controller_name:
            # A recorder says when it has matched every topic: nothing of the run is lost.
            # The graph names an external controller (controller_active) once it knows it.
            self.create_subscription(DiagnosticArray, topics.EVENTS, self._on_event,
                                     qos.EVENTS_QOS)
        details = {'scenario': scenario.name,
                   'mass': get('mass').value or scenario.mass or 'nominal'}
        if model is not QuarterCarModel:
            # What a bag's reader needs to score it (the quarter car's events stay as before).
            details.update(model=model.NAME, channels=','.join(model.CHANNELS),
                           actuators=','.join(model.ACTUATORS))
        self.supervisor = PlantSupervisor(self.stepper, settings, self._peers,
                                          time.monotonic(), details, self.io.force_topic)
        # Real time: the deadline loop's thread steps; the executor only hands inputs over.
        self.commands = Slot()      # (stamp ns, force N, arrival s): the latest only
        self.inbox = Inbox()        # (call, *args) for the loop's thread, in order
        self._taken_command = None
        self._loop_done = False
        self.loop: DeadlineLoop | None = None
        self.timer = None if self.supervisor.realtime else self.create_timer(
            WATCHDOG_PERIOD, self._on_timer)
        self.publishers_timer = self.create_timer(PUBLISHERS_PERIOD, self._count_publishers)
        # Made at the first sample, then refilled: no message allocated per step.
        self._state_msg: JointState | None = None
        self._applied_msg: WrenchStamped | JointState | None = None
        self._bad_force_warned = False
        named = '' if model is QuarterCarModel else f' {model.NAME}'
        self.get_logger().info(
            f'{settings.mode}{named} plant: scenario {scenario.name}, '
            f'{self.stepper.steps} steps of {params.step * 1e3:g} ms, mass {mass.describe()}')
        if self.supervisor.realtime:
            realtime_node.setup(self, self.events_pub, _process_measures(hygiene), 'plant',
                                more=lambda: self._start_loop(hygiene))
        else:
            realtime_node.setup(self, self.events_pub, hygiene, 'plant')

    def _declare_parameters(self) -> None:
        declare = self.declare_parameter
        declare('model', QuarterCarModel.NAME,
                _param(f'vehicle model: one of {", ".join(model_names())}'))
        declare('scenario', 'bump', _param('scenario name or YAML path'))
        declare('mass', '', _param("mass schedule of plant.yaml ('' = scenario's or nominal)"))
        declare('mode', DEFAULTS.mode, _param('lockstep (deterministic) or realtime'))
        declare('duration', 0.0, _param("sim time to run, s (0 = the scenario's duration)"))
        declare('config_dir', '', _param("configuration directory ('' = default lookup)"))
        declare('command_timeout', DEFAULTS.command_timeout,
                _param('s of wall time without a valid command before the plant goes '
                       'passive (> 0)', read_only=False))
        declare('road_timeout', DEFAULTS.road_timeout,
                _param('s of wall time without the road samples of the next step before the '
                       'plant goes on over a flat road at the last height (> 0)'))
        declare('startup_timeout', DEFAULTS.startup_timeout,
                _param('s of wall time to wait for controller and road before starting '
                       'passive (> 0)'))
        declare('wait_for_subscribers', DEFAULTS.wait_for_subscribers,
                _param('state subscribers (controller, recorder, ...) needed before step 0'))
        declare('clock_every', DEFAULTS.clock_every,
                _param('publish /clock every this many steps (>= 1; the state carries every '
                       'stamp)'))
        declare('wait_for_recorders', DEFAULTS.wait_for_recorders,
                _param("recorders whose 'recorder_ready' event is needed before step 0"))
        declare('wait_for_controller_name', DEFAULTS.wait_for_controller_name,
                _param("wait before step 0 for a 'controller_active' event naming an "
                       'external controller (the graph sends it); end the run without one by '
                       'startup_timeout'))
        realtime_node.declare(self, enabled=self.get_parameter('mode').value == 'realtime',
                              spin_wait=True)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _with_limits(self, params: PlantParams) -> PlantParams:
        """
        Return ``params`` with the actuator and limit options of the node's parameters.

        Declared with the file's values as defaults, and checked as the file's fields are.
        """
        sections = {'actuator': {'bandwidth': params.actuator_bandwidth,
                                 'rate_limit': params.actuator_rate_limit,
                                 'delay': params.actuator_delay,
                                 'kind': params.actuator_kind,
                                 'damping_min': params.damper_damping_min,
                                 'damping_max': params.damper_damping_max,
                                 'response_time': params.damper_response_time},
                    'bump_stop': {'enabled': params.bump_stop,
                                  'stiffness': params.bump_stop_stiffness,
                                  'damping': params.bump_stop_damping},
                    'tire': {'liftoff': params.tire_liftoff}}
        for section, values in sections.items():
            for name, default in values.items():
                # Any type: the file's checks below name the parameter and the reason.
                values[name] = self.declare_parameter(
                    f'{section}.{name}', default, ParameterDescriptor(
                        description=f'plant.yaml {section}.{name} (docs/sensors.md)',
                        read_only=True, dynamic_typing=True)).value
        return replace(params, **parse_limits(Fields(sections, 'plant node parameters')))

    @property
    def FLUSH_TIMEOUT(self) -> float:  # noqa: N802 - the name run_node looks up
        """
        Return the s to wait at the end for every subscriber to acknowledge everything.

        Real time: longer than a recorder waits for a repaired tail (its ``TAIL_WAIT``), so
        the plant's next heartbeat, which brings the repair, still comes.
        """
        return 8.0 if self.supervisor.realtime else 3.0

    @property
    def command_timeout(self) -> float:
        """Return the s of wall time without a valid command before the plant goes passive."""
        return self.supervisor.settings.command_timeout

    @property
    def counts(self) -> dict[str, int]:
        """Return the steps done and the fault and timing counts, as 'finished' has them."""
        return self.supervisor.counts

    @property
    def done(self) -> bool:
        """Return True after the last step (in real time: its last publication, or a crash)."""
        if not self.supervisor.realtime:
            return self.supervisor.done
        return self._loop_done or self._loop_failed()

    def _loop_failed(self) -> bool:
        """Return True, once saying why, when the deadline loop's thread ended on an error."""
        error = None if self.loop is None else self.loop.error
        if error is not None and not self._loop_done:
            self._loop_done = True
            self.get_logger().error(f'the real-time loop ended on an error: {error!r}')
        return error is not None

    @property
    def exit_status(self) -> int:
        """Return the process status :func:`run_node` exits with: 1 if an error ended the run."""
        failed = self.supervisor.aborted or (self.loop is not None
                                             and self.loop.error is not None)
        return EXIT_FAILED if failed else EXIT_OK

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == 'command_timeout':
                value = parameter.value
                if not isinstance(value, (int, float)) or not math.isfinite(value) \
                        or value <= 0.0:
                    return SetParametersResult(
                        successful=False,
                        reason=f'command_timeout: must be a positive number (got {value!r})')
                self.supervisor.settings.command_timeout = float(value)
        return SetParametersResult(successful=True)

    # -- inputs ----------------------------------------------------------------------------
    def _peers(self) -> tuple[int, int]:
        return self.state_pub.get_subscription_count(), self.force_sub.get_publisher_count()

    def _call(self, call: Callable[..., list | None], *args) -> None:
        """Lockstep: call the supervisor and publish; real time: hand it to the loop."""
        if self.supervisor.realtime:
            self.inbox.put(call, *args)
        else:
            self._publish(call(*args) or [])

    def _on_road(self, data: bytes) -> None:
        try:
            chunk = road_layout.decode_road(data, self.stepper.grid_ns)
            heights, velocities = self.io.road_of(chunk)
        except ValueError as exc:
            event = self.supervisor.event('bad_road_message', 'error', reason=str(exc))
            self._call(lambda: [event])
            return
        self._call(self.supervisor.on_road, chunk.first_index, heights, velocities,
                   time.monotonic())

    def _on_force(self, msg: WrenchStamped | JointState) -> None:
        try:
            stamp_ns, force = self.io.force_from_msg(msg)
        except ValueError as exc:
            if not self._bad_force_warned:     # once: a wrong publisher sends every step
                self._bad_force_warned = True
                event = self.supervisor.event('bad_force_message', 'error', reason=str(exc))
                self._call(lambda: [event])
            return
        if self.supervisor.realtime:
            # One reference swapped: the loop takes the newest command at its deadline.
            self.commands.put((stamp_ns, force, time.monotonic()))
        else:
            self._publish(self.supervisor.on_command(stamp_ns, force, time.monotonic()))

    def _on_event(self, msg: DiagnosticArray) -> None:
        events = convert.event_from_msg(msg)
        self._call(self.supervisor.on_recorder_ready, sum(
            e['kind'] == 'recorder_ready' for e in events))
        if any(e['kind'] == 'controller_active' and e.get('external') == 'true'
               for e in events):
            self._call(self.supervisor.on_controller_named)

    def _on_timer(self) -> None:
        self._publish(self.supervisor.on_tick(time.monotonic()))

    def _count_publishers(self) -> None:
        if not self.supervisor.done:
            self._call(self.supervisor.on_publishers, self.force_sub.get_publisher_count(),
                       self.road_sub.get_publisher_count())

    # -- the real-time loop ----------------------------------------------------------------
    def _start_loop(self, hygiene: RealtimeSettings) -> list[Outcome]:
        """Start the deadline loop's thread; return the GIL's, its clock's, its priority's."""
        def setup() -> list[Outcome]:
            if not (hygiene.enabled and hygiene.priority):
                return [Outcome('loop_priority', 'off', 'realtime.priority is 0 or the '
                                'measures are off')]
            # Above the executor's thread: the deadline preempts the callbacks.
            return [raise_priority(hygiene.priority, tids=[0], measure='loop_priority')]

        gil = (shorten_gil_switch(GIL_SWITCH) if hygiene.enabled
               else Outcome('gil', 'off', 'realtime.enabled is false'))
        spin_ns = int(round(hygiene.spin_wait * 1e9)) if hygiene.enabled else 0
        self.loop = DeadlineLoop(self.stepper.params.step, self.on_deadline, setup,
                                 sleep=spinning(spin_ns) if spin_ns else None,
                                 name='plant-deadlines')
        return [gil] + self.loop.start()

    def on_deadline(self, deadline_ns: int, now_ns: int, passed: int) -> bool:
        """
        Take the inputs, do the steps due and publish: the loop's body, in its thread.

        Returns False after the last step's messages are out: the loop ends.
        """
        supervisor = self.supervisor
        out: list[Sample | Applied | Event] = []
        for call, *args in self.inbox.drain():
            out += call(*args) or []
        command = self.commands.value
        if command is not self._taken_command:
            self._taken_command = command
            out += supervisor.on_command(*command)
        out += supervisor.on_tick(now_ns * 1e-9, deadline_ns * 1e-9)
        self._publish(out)
        if supervisor.done:
            self._loop_done = True
            return False
        return True

    def destroy_node(self) -> None:
        """Stop the deadline loop's thread first: it publishes on this node."""
        if self.loop is not None:
            self.loop.stop()
        super().destroy_node()

    # -- outputs ---------------------------------------------------------------------------
    def _publish(self, outputs: list[Sample | Applied | Event]) -> None:
        for out in outputs:
            if isinstance(out, Sample):
                # Each message costs tens of microseconds, so the IMU (a copy of the state's
                # body acceleration) goes out only to a subscriber.
                self._state_msg = self.io.state_msg(out.sample, out.ns, self._state_msg)
                self.state_pub.publish(self._state_msg)
                if self.imu_pub.get_subscription_count():
                    self.imu_pub.publish(self.io.imu_msg(out.sample, out.ns))
                if out.clock:
                    self.clock_pub.publish(convert.clock_msg(out.ns))
            elif isinstance(out, Applied):
                if self.applied_pub.get_subscription_count():
                    self._applied_msg = self.io.applied_msg(out.force, out.ns,
                                                            self._applied_msg)
                    self.applied_pub.publish(self._applied_msg)
            else:
                # Named 'plant' whatever the node is called: the others look for that name.
                publish_event(self, self.events_pub, out.ns, out.kind, out.level, out.details,
                              source='plant')
        if self.supervisor.done:
            if self.timer is not None:
                self.timer.cancel()
            if not self.supervisor.realtime:
                # Real time: this is the loop's thread, the timer the executor's; the
                # timer's callback does nothing once the run is done.
                self.publishers_timer.cancel()
            release_gc()


def _process_measures(hygiene: RealtimeSettings) -> RealtimeSettings:
    """Return the process's measures in real time: its threads one priority below the loop."""
    return replace(hygiene, priority=max(hygiene.priority - 1, 1)) if hygiene.priority \
        else hygiene


def main(args=None) -> int:
    return run_node(PlantNode, args)


if __name__ == '__main__':
    sys.exit(main())
