"""Plant node: the quarter car at a fixed 1 kHz step, publishing sim time and its state.

Lockstep (default): step k is integrated once the command answering sample k and the road
samples of step k have arrived, as fast as the loop allows; the trajectory equals
``suspension simulate``'s. Real-time: a wall-clock timer at the step period, the latest
command held, late and missed steps counted. In both, a watchdog applies the passive force
when no valid command arrives in time, reports it on the events topic, and carries on.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock

from suspension_msgs_py import topics
from suspension_msgs_py.ros import convert
from suspension_msgs_py.ros.runner import StartupError, run_node
from suspension_msgs_py.config import ConfigError, config_dir
from suspension_sim.params import load_plant
from suspension_sim.plant import PASSIVE_FORCE
from suspension_sim.scenario import load_scenario
from suspension_sim.stepper import PlantStepper
from suspension_msgs_py.ros import qos
from suspension_msgs_py import timebase

MODES = ('lockstep', 'realtime')
WATCHDOG_PERIOD = 0.005     # s wall: how often the lockstep watchdog looks
FAILSAFE_BATCH = 50         # passive steps per watchdog tick while no controller answers
RESEND_PERIOD = 0.25        # s wall: re-offer sample 0 until the first command arrives
RECOVERY_WINDOW = 200       # steps: a command this recent shows the controller is back
STATS_EVERY = 1000          # steps between real-time timing reports


def _param(description: str, read_only: bool = True) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=read_only)


class PlantNode(Node):
    """Quarter-car plant; publishes /clock, state, body IMU, applied force and events."""

    FLUSH_ON_EXIT = True    # its 'finished' event and last states must reach everyone

    def __init__(self, **kwargs) -> None:
        super().__init__('plant', **kwargs)
        self.done = False
        declare = self.declare_parameter
        declare('scenario', 'bump', _param('scenario name or YAML path'))
        declare('mass', '', _param("mass schedule of plant.yaml ('' = scenario's or nominal)"))
        declare('mode', 'lockstep', _param('lockstep (deterministic) or realtime'))
        declare('duration', 0.0, _param("sim time to run, s (0 = the scenario's duration)"))
        declare('config_dir', '', _param("configuration directory ('' = default lookup)"))
        declare('command_timeout', 0.5,
                _param('s of wall time without a valid command before the plant goes '
                       'passive (> 0)', read_only=False))
        declare('road_timeout', 1.0,
                _param('s of wall time without the road samples of the next step before the '
                       'plant goes on over a flat road at the last height (> 0)'))
        declare('startup_timeout', 30.0,
                _param('s of wall time to wait for controller and road before starting '
                       'passive (> 0)'))
        declare('wait_for_subscribers', 1,
                _param('state subscribers (controller, recorder, ...) needed before step 0'))
        declare('clock_every', 10,
                _param('publish /clock every this many steps (>= 1; the state carries every '
                       'stamp)'))
        declare('wait_for_recorders', 0,
                _param("recorders whose 'recorder_ready' event is needed before step 0"))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        get = self.get_parameter
        self.mode = get('mode').value
        if self.mode not in MODES:
            raise StartupError(f"mode: must be one of {', '.join(MODES)} (got {self.mode!r})")
        for name in ('command_timeout', 'startup_timeout', 'road_timeout'):
            if not get(name).value > 0.0:
                raise StartupError(f'{name}: must be positive (got {get(name).value!r})')
        self.command_timeout = float(get('command_timeout').value)
        self.startup_timeout = float(get('startup_timeout').value)
        self.road_timeout = float(get('road_timeout').value)
        self.wait_for_subscribers = int(get('wait_for_subscribers').value)
        self.wait_for_recorders = int(get('wait_for_recorders').value)
        self.clock_every = int(get('clock_every').value)
        if self.clock_every < 1:
            raise StartupError(f'clock_every: must be at least 1 (got {self.clock_every})')
        self.recorders_ready = 0
        try:
            directory = config_dir(get('config_dir').value or None)
            self.params = load_plant(directory / 'plant.yaml')
            self.scenario = load_scenario(get('scenario').value, directory)
            self.mass_name = get('mass').value or self.scenario.mass or 'nominal'
            mass = self.params.mass_schedule(get('mass').value or self.scenario.mass)
            duration = float(get('duration').value) or self.scenario.duration
            if not 0.0 < duration <= 1e6:
                raise ConfigError(f'duration: must be positive (got {duration!r})')
            self.stepper = PlantStepper(self.params, mass, duration)
        except (ConfigError, ValueError) as exc:
            raise StartupError(str(exc)) from None

        self.state_pub = self.create_publisher(JointState, topics.STATE, qos.DATA_QOS)
        self.imu_pub = self.create_publisher(Imu, topics.BODY_IMU, qos.DATA_QOS)
        self.applied_pub = self.create_publisher(WrenchStamped, topics.APPLIED_FORCE,
                                                 qos.DATA_QOS)
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, qos.CLOCK_QOS)
        self.events_pub = self.create_publisher(DiagnosticArray, topics.EVENTS,
                                                qos.EVENTS_QOS)
        self.create_subscription(JointState, topics.ROAD, self._on_road, qos.ROAD_QOS)
        self.force_sub = self.create_subscription(WrenchStamped, topics.FORCE, self._on_force,
                                                  qos.DATA_QOS)
        if self.wait_for_recorders:
            # A recorder says when it has matched every topic: nothing of the run is lost.
            self.create_subscription(DiagnosticArray, topics.EVENTS, self._on_event,
                                     qos.EVENTS_QOS)

        self.started = False
        self.failsafe = False
        self.pending_command: float | None = None
        self.latest_command = PASSIVE_FORCE       # real-time mode: held between commands
        self.counts = {'steps': 0, 'saturated': 0, 'rejected': 0, 'timeouts': 0,
                       'stale_commands': 0, 'passive_steps': 0, 'late': 0, 'missed': 0,
                       'road_held_steps': 0}
        self.created_at = time.monotonic()
        self.sent_at = self.created_at
        self.last_command_at = self.created_at
        self.first_command_seen = False
        self.road_warned = False
        self.road_lost = False
        self.road_wait_since: float | None = None
        self.tick_lateness: list[float] = []
        self.schedule_lateness: list[float] = []
        self._timing([0.0], [0.0])   # numpy's first percentile call is slow: not mid-run
        self.last_tick: float | None = None
        period = WATCHDOG_PERIOD if self.mode == 'lockstep' else self.params.step
        self.timer = self.create_timer(period, self._on_timer)
        self.get_logger().info(
            f'{self.mode} plant: scenario {self.scenario.name}, {self.stepper.steps} steps of '
            f'{self.params.step * 1e3:g} ms, mass {mass.describe()}')

    # -- parameters ------------------------------------------------------------------------
    def _on_set_parameters(self, parameters) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == 'command_timeout':
                value = parameter.value
                if not isinstance(value, (int, float)) or not math.isfinite(value) \
                        or value <= 0.0:
                    return SetParametersResult(
                        successful=False,
                        reason=f'command_timeout: must be a positive number (got {value!r})')
                self.command_timeout = float(value)
        return SetParametersResult(successful=True)

    # -- events ----------------------------------------------------------------------------
    def event(self, kind: str, level: str = 'warn', at_ns: int | None = None,
              **details) -> None:
        ns = self.stepper.time_ns() if at_ns is None else at_ns
        self.events_pub.publish(convert.event_msg(ns, 'plant', kind, level, details))
        text = f'{kind} at t={ns / timebase.NS_PER_S:.3f} s {details if details else ""}'
        # rclpy refuses one call site logging at changing severities: one call per level.
        if level == 'ok':
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    # -- inputs ----------------------------------------------------------------------------
    def _on_road(self, msg: JointState) -> None:
        try:
            first, heights, velocities = convert.road_from_msg(msg, self.stepper.grid_ns)
        except ValueError as exc:
            self.event('bad_road_message', 'error', reason=str(exc))
            return
        self.stepper.add_road(first, heights, velocities)
        if self.started and self.mode == 'lockstep':
            self._step_while_ready()

    def _on_force(self, msg: WrenchStamped) -> None:
        ns, force = convert.force_from_msg(msg)
        k = self.stepper.index_of(ns)
        now = time.monotonic()
        if self.mode == 'realtime':
            if k is not None and k <= self.stepper.k:
                self.latest_command = force
                self.last_command_at = now
                self._recover_if_failsafe()
            return
        if not self.started or self.stepper.finished:
            return
        if self.failsafe and k is not None and k >= self.stepper.k - RECOVERY_WINDOW:
            self._recover_if_failsafe()
        if k == self.stepper.k and self.pending_command is None and not self.failsafe:
            self.first_command_seen = True
            self.last_command_at = now
            self.pending_command = force
            self._step_while_ready()
        else:
            self.counts['stale_commands'] += 1

    def _on_event(self, msg: DiagnosticArray) -> None:
        self.recorders_ready += sum(e['kind'] == 'recorder_ready'
                                    for e in convert.event_from_msg(msg))

    def _recover_if_failsafe(self) -> None:
        if self.failsafe:
            self.failsafe = False
            self.event('controller_recovered', 'ok')

    # -- stepping --------------------------------------------------------------------------
    def _publish_sample(self) -> None:
        ns = self.stepper.time_ns()
        sample = self.stepper.sample()
        # State first: the controller starts computing while the rest is published. Each
        # message costs tens of microseconds, so the IMU (a copy of the state's body
        # acceleration) goes out only to a subscriber, and /clock every clock_every steps.
        self.state_pub.publish(convert.state_msg(sample, ns))
        self.sent_at = time.monotonic()
        if self.imu_pub.get_subscription_count():
            self.imu_pub.publish(convert.imu_msg(sample, ns))
        if self.stepper.k % self.clock_every == 0 or self.stepper.finished:
            self.clock_pub.publish(convert.clock_msg(ns))

    def _advance(self, command: float) -> None:
        ns = self.stepper.time_ns()
        actuator = self.stepper.advance(command)
        self._publish_sample()
        if self.applied_pub.get_subscription_count():
            self.applied_pub.publish(convert.force_msg(actuator.applied, ns))
        self.counts['steps'] += 1
        if actuator.saturated:
            if not self.counts['saturated']:
                self.event('actuator_saturated', 'warn', ns, commanded=actuator.commanded)
            self.counts['saturated'] += 1
        if actuator.rejected:
            if not self.counts['rejected'] or self.counts['rejected'] % 1000 == 0:
                self.event('command_rejected', 'error', ns, commanded=actuator.commanded,
                           count=self.counts['rejected'] + 1)
            self.counts['rejected'] += 1
        if self.stepper.finished:
            self._finish()

    def _road_for_step(self) -> bool:
        """True when the current step's road is there, or is held after a road timeout."""
        if self.stepper.road_ready():
            self.road_wait_since = None
            if self.road_lost:
                self.road_lost = False
                self.event('road_recovered', 'ok')
            return True
        now = time.monotonic()
        if not self.road_lost:
            if self.road_wait_since is None:
                self.road_wait_since = now
            if now - self.road_wait_since <= self.road_timeout:
                return False
            self.road_lost = True
            self.event('road_timeout', 'error',
                       reason=f'no road samples for {self.road_timeout:g} s',
                       action='flat road at the last height')
        self.stepper.hold_road()
        self.counts['road_held_steps'] += 1
        return True

    def _step_while_ready(self) -> None:
        while (self.pending_command is not None and not self.stepper.finished
               and self._road_for_step()):
            command, self.pending_command = self.pending_command, None
            self._advance(command)

    def _start(self) -> None:
        self.started = True
        self.event('started', 'ok', mode=self.mode, steps=self.stepper.steps,
                   scenario=self.scenario.name, mass=self.mass_name,
                   mass_schedule=self.stepper.car.mass.describe())
        self._publish_sample()
        self.last_command_at = time.monotonic()
        self.period_start = time.monotonic()

    def _ready_to_start(self) -> bool:
        return (self.stepper.road_ready()
                and self.recorders_ready >= self.wait_for_recorders
                and self.state_pub.get_subscription_count() >= self.wait_for_subscribers
                and self.force_sub.get_publisher_count() >= 1)

    def _timing(self, jitter: list[float], lateness: list[float]) -> dict[str, str]:
        """Counts, tick-period jitter and lateness behind the schedule (ms) for an event."""
        details = dict(self.counts)
        for name, values in (('jitter', jitter), ('lateness', lateness)):
            if values:
                ms = np.abs(np.array(values)) * 1e3
                p50, p99 = np.percentile(ms, [50, 99])
                details.update({f'{name}_p50_ms': f'{p50:.4f}', f'{name}_p99_ms': f'{p99:.4f}',
                                f'{name}_max_ms': f'{ms.max():.4f}'})
        return details

    def _finish(self) -> None:
        details = self._timing(self.tick_lateness, self.schedule_lateness)
        # Wall time from sample 0 to the last step: the loop's rate, seen by the plant.
        details['loop_seconds'] = f'{time.monotonic() - self.period_start:.6f}'
        self.summary = details
        self.event('finished', 'ok', **details)
        self.timer.cancel()
        self.done = True

    def _on_timer(self) -> None:
        now = time.monotonic()
        if self.done:
            return
        if not self.started:
            if self._ready_to_start():
                self._start()
            elif now - self.created_at > self.startup_timeout:
                if self.stepper.road_ready():
                    self.event('startup_timeout', 'error',
                               subscribers=self.state_pub.get_subscription_count(),
                               controllers=self.force_sub.get_publisher_count())
                    self._start()
                    self._enter_failsafe('no controller at start')
                elif not self.road_warned:
                    # Without a road the plant cannot step: say so, and keep waiting.
                    self.road_warned = True
                    self.event('startup_timeout', 'error', reason='no road samples yet; is '
                               'the road node (or a player) running?')
            return
        if self.mode == 'realtime':
            self._realtime_tick(now)
            return
        if self.failsafe:
            for _ in range(FAILSAFE_BATCH):
                if self.stepper.finished or not self._road_for_step():
                    break
                self.counts['passive_steps'] += 1
                self._advance(PASSIVE_FORCE)
            return
        if self.pending_command is not None:
            self._step_while_ready()        # waiting for the road: the road watchdog
            return
        if now - self.sent_at > self.command_timeout:
            if not self.first_command_seen and now - self.created_at < self.startup_timeout:
                # Discovery may lag behind the match count: offer sample 0 again.
                if now - self.sent_at > RESEND_PERIOD:
                    self._publish_sample()
                return
            self._enter_failsafe(f'no command for {self.command_timeout:g} s')
        elif not self.first_command_seen and now - self.sent_at > RESEND_PERIOD:
            self._publish_sample()

    def _enter_failsafe(self, reason: str) -> None:
        self.failsafe = True
        self.counts['timeouts'] += 1
        self.event('controller_timeout', 'error', reason=reason, action='passive force')

    def _realtime_tick(self, now: float) -> None:
        # Sim time follows the wall clock: do the step due now, and any the timer missed.
        # Ticks fall near multiples of the period: rounding keeps a few microseconds of
        # dispatch jitter from pushing a step into the next tick.
        if self.last_tick is not None:
            self.tick_lateness.append(now - self.last_tick - self.params.step)
        self.last_tick = now
        due = int(round((now - self.period_start) / self.params.step))
        behind = due - self.counts['steps']
        if behind <= 0:
            return
        if behind > 1:
            self.counts['missed'] += behind - 1
            self.counts['late'] += 1
        if now - self.last_command_at > self.command_timeout and not self.failsafe:
            self._enter_failsafe(f'no command for {self.command_timeout:g} s')
        for _ in range(behind):
            if self.stepper.finished or not self._road_for_step():
                break
            command = PASSIVE_FORCE if self.failsafe else self.latest_command
            if self.failsafe:
                self.counts['passive_steps'] += 1
            # How far behind its wall-clock deadline this step is integrated.
            self.schedule_lateness.append(
                now - self.period_start - (self.counts['steps'] + 1) * self.params.step)
            self._advance(command)
            if self.counts['steps'] % STATS_EVERY == 0 and not self.done:
                self.event('realtime_stats', 'ok',
                           **self._timing(self.tick_lateness[-STATS_EVERY:],
                                          self.schedule_lateness[-STATS_EVERY:]))


def main(args=None) -> int:
    return run_node(PlantNode, args)


if __name__ == '__main__':
    sys.exit(main())
