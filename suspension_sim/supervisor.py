"""
The plant's supervision: start-up gating, watchdogs, fail-safe and real-time pacing (no ROS).

:class:`PlantSupervisor` wraps a :class:`~suspension_sim.stepper.PlantStepper` and decides,
from what the plant node hands it (road chunks, force commands, timer ticks), when a step
is integrated and with which force. Every call takes the wall time (s, monotonic) and
returns what to publish, in order, as plain records (:class:`Sample`, :class:`Applied`,
:class:`Event`); the node converts and publishes them.

Lockstep: step k is integrated once the command answering sample k and the road samples of
step k have arrived; the trajectory equals ``suspension simulate``'s. Real time: the
node's loop ticks at absolute deadlines and the steps due by the wall clock are integrated,
each with the answer to its sample, or, when that is late, the latest command held
(zero-order hold) and counted as the controller's deadline miss (``controller_misses``),
apart from the plant's own missed steps; :class:`~suspension_sim.timing.RealtimeStats`
times them. In both, a watchdog applies the passive force when no
valid command arrives in time, and the car goes on over a flat road at the last height
when the road stops arriving.

Start-up, in both modes: sample 0 is offered again every :data:`RESEND_PERIOD` until the
first valid command (discovery may lag behind the match count); these re-offers never
restart a timeout. In real time the clock starts only then: no step is integrated before
the controller's first answer to sample 0, and the step deadlines are counted from the
loop's deadline that took it (a controller's real-time setup, gc freeze and memory lock,
may outlast the command timeout: a clock running meanwhile would score a passive car);
``realtime_stats`` and ``finished`` say how long the plant waited (``first_answer_wait_s``,
from the first offer). A controller that has not answered sample 0 ``startup_timeout`` s
after its first offer, silent or answering with stamps of no sample of this run (``now()``
instead of the state's stamp, the usual mistake), ends the run: one
``controller_no_answer`` error naming the topic, the stamp expected and what arrived, no
``finished`` event, and the plant exits with a failure status. A run without any
controller matched at the start-up timeout runs passive instead (``startup_timeout`` then
``controller_timeout``; in real time its clock starts then).

Commands that are not used are told apart: a duplicate answer to the sample just passed
(harmless: the answer to a re-offer) is ``duplicate_commands``; an answer to an older
sample is ``stale_commands``, unless the watchdog had already stepped that sample with the
passive force: such an answer is ``late_commands`` (the controller fell behind, which
``timeouts`` and ``passive_steps`` already count; its own answers, not another's); a stamp
of no sample this plant has offered (off the grid, ahead of the plant, before 0 or after
the end) is ``foreign_commands``. More than one
publisher on the command or road topic is reported once per topic (``extra_publishers``)
and counted (``command_publishers``, ``road_publishers``: the most seen).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable, Mapping, NamedTuple, Sequence

from suspension_msgs_py import topics
from suspension_msgs_py.topics import PASSIVE_FORCE
from suspension_sim.plant import PlantSample
from suspension_sim.stepper import PlantStepper
from suspension_sim.timing import RealtimeStats, RECENT

__all__ = ['Applied', 'Event', 'PlantSupervisor', 'RealtimeStats', 'Sample',
           'SupervisorSettings']

MODES = ('lockstep', 'realtime')
FAILSAFE_BATCH = 50         # passive steps per lockstep tick while no controller answers
RESEND_PERIOD = 0.25        # s wall: re-offer sample 0 until the first command arrives
RECOVERY_WINDOW = 200       # steps: a command this recent shows the controller is back
STATS_EVERY = RECENT        # steps between real-time timing reports (each over its own)
REJECTED_EVERY = 1000       # rejected commands between two command_rejected events
MISS_REPORT_EVERY = 1000    # steps between two controller_deadline_miss events at most
#: A step's command is the controller's miss only when its sample went out at least this
#: many periods before the step was integrated; a shorter wait is the plant's own lateness
#: (a burst of late steps gives the controller no time), and the hold is counted apart.
CONTROLLER_BUDGET = 0.5


class Sample(NamedTuple):
    """The plant's measurement at sim time ``ns`` (integer ns); ``clock``: /clock too."""

    ns: int
    sample: PlantSample
    clock: bool


class Applied(NamedTuple):
    """The force (N) the actuator applied over the step that started at ``ns``."""

    ns: int
    force: float


class Event(NamedTuple):
    """An event of the plant at sim time ``ns``; ``level`` is a key of ``topics.LEVELS``."""

    ns: int
    kind: str
    level: str
    details: dict[str, object]


@dataclass
class SupervisorSettings:
    """
    The supervision parameters; wall-clock times in s. Refused with a ValueError.

    Attributes
    ----------
    mode : str
        One of :data:`MODES`.
    command_timeout : float
        s without a valid command before the plant goes passive (> 0); may change in a run.
    road_timeout : float
        s without the road samples of the next step before the road is held (> 0).
    startup_timeout : float
        s to wait for controller and road before starting passive (> 0).
    wait_for_subscribers : int
        State subscribers needed before step 0.
    wait_for_recorders : int
        ``recorder_ready`` events needed before step 0.
    wait_for_controller_name : bool
        Step 0 waits for the controller's name too (an external controller, named by the
        graph's ``controller_active``): a run under another name is not the user's. Not
        named ``startup_timeout`` s after the plant's creation while a controller is
        matched, the run ends (``controller_unnamed``).
    clock_every : int
        Publish /clock every this many steps (>= 1).

    """

    mode: str = 'lockstep'
    command_timeout: float = 0.5
    road_timeout: float = 1.0
    startup_timeout: float = 30.0
    wait_for_subscribers: int = 1
    wait_for_recorders: int = 0
    wait_for_controller_name: bool = False
    clock_every: int = 10

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode: must be one of {', '.join(MODES)} (got {self.mode!r})")
        for name in ('command_timeout', 'startup_timeout', 'road_timeout'):
            if not getattr(self, name) > 0.0:
                raise ValueError(f'{name}: must be positive (got {getattr(self, name)!r})')
        if self.clock_every < 1:
            raise ValueError(f'clock_every: must be at least 1 (got {self.clock_every})')


class PlantSupervisor:
    """
    Decides when the plant steps, with which force, and what it reports.

    Parameters
    ----------
    stepper : PlantStepper
        The plant, at step 0.
    settings : SupervisorSettings
        Timeouts and start-up conditions; ``command_timeout`` is read at every check.
    peers : callable
        ``peers() -> (state subscribers, command publishers)`` matched now.
    now : float
        Wall time (s) of the plant's creation: the start-up timeout runs from it.
    run_details : mapping, optional
        Details of the run for the ``started`` event (scenario, mass, ...).
    force_topic : str
        The topic the commands come on, as the events name it (a model with several
        actuators has its own, :func:`~suspension_msgs_py.topics.force_topics`).

    """

    def __init__(self, stepper: PlantStepper, settings: SupervisorSettings,
                 peers: Callable[[], tuple[int, int]], now: float,
                 run_details: Mapping[str, object] | None = None,
                 force_topic: str = topics.FORCE) -> None:
        self.stepper = stepper
        self.settings = settings
        self.peers = peers
        self.run_details = dict(run_details or {})
        self.realtime = settings.mode == 'realtime'
        self.force_topic = force_topic
        self.stats = RealtimeStats(stepper.params.step)
        self.started = False
        self.failsafe = False
        self.done = False
        self.pending_command: float | None = None   # lockstep: the command for step k
        self.latest_command = PASSIVE_FORCE          # real time: held between commands
        self.answered_k = -1        # real time: the sample the latest command answered
        self.miss_reported_k: int | None = None
        self.tally = dict.fromkeys(('saturated', 'rejected', 'timeouts', 'stale_commands',
                                    'duplicate_commands', 'foreign_commands',
                                    'late_commands', 'passive_steps', 'road_held_steps',
                                    'command_publishers', 'road_publishers',
                                    'controller_misses', 'plant_held_commands', 'clipped'), 0)
        self.last_foreign_ns: int | None = None
        # Lockstep: the steps the watchdog gave the passive force, as [first, end) blocks.
        self.passive_blocks: list[list[int]] = []
        self.zero_offers = 0        # times sample 0 was offered (re-offers until answered)
        self.aborted = False        # the run was ended by an error: the node exits failing
        self.recorders_ready = 0
        self.controller_named = False
        self.created_at = self.sent_at = self.last_command_at = now
        self.started_at = now       # wall time of sample 0: set again at the start
        self.first_command_seen = False
        # Real time: started, the clock waits for the controller's first answer to sample 0.
        self.awaiting_answer = False
        self.first_answer_at: float | None = None
        self.first_answer_wait: float | None = None     # s from the first offer to it
        self.road_warned = False
        self.road_lost = False
        self.road_wait_since: float | None = None
        self._out: list[Sample | Applied | Event] = []

    @property
    def counts(self) -> dict[str, int]:
        """Return the steps done and every fault and timing count, as ``finished`` has them."""
        tally, stats = self.tally, self.stats
        return {'steps': self.stepper.k, 'saturated': tally['saturated'],
                'rejected': tally['rejected'], 'timeouts': tally['timeouts'],
                'stale_commands': tally['stale_commands'],
                'duplicate_commands': tally['duplicate_commands'],
                'foreign_commands': tally['foreign_commands'],
                'late_commands': tally['late_commands'],
                'command_publishers': tally['command_publishers'],
                'road_publishers': tally['road_publishers'],
                'passive_steps': tally['passive_steps'], 'late': stats.late,
                'missed': stats.missed, 'road_held_steps': tally['road_held_steps'],
                # A semi-active damper's steps that could not give the command (active: 0).
                'clipped': tally['clipped'],
                # Real time only: the controller's deadline misses, apart from the plant's.
                **({'controller_misses': tally['controller_misses'],
                    'plant_held_commands': tally['plant_held_commands']}
                   if self.realtime else {})}

    def event(self, kind: str, level: str = 'warn', at_ns: int | None = None,
              **details) -> Event:
        """Return an event at sim time ``at_ns`` (default: the current sample's)."""
        return Event(self.stepper.time_ns() if at_ns is None else at_ns, kind, level, details)

    # -- inputs: each returns what to publish ----------------------------------------------
    def on_road(self, first_index: int, heights: Sequence[float],
                velocities: Sequence[float], now: float) -> list:
        """Store road samples at grid indices ``first_index, ...``; step if they were due."""
        self.stepper.add_road(first_index, heights, velocities)
        if self.started and not self.realtime:
            self._step_while_ready(now)
        return self._take()

    def on_command(self, stamp_ns: int, force: float, now: float) -> list:
        """Take a force command (N) answering the sample stamped ``stamp_ns``."""
        k = self.stepper.index_of(stamp_ns)
        if self.realtime:
            if not self.started:
                pass                # no sample offered yet: nothing to answer (as lockstep)
            elif k is None or k < 0 or k > self.stepper.k:
                self.tally['foreign_commands'] += 1
                self.last_foreign_ns = stamp_ns
            elif k >= self.answered_k:
                # The newest answer is held until the next one (zero-order hold).
                self.latest_command, self.answered_k = force, k
                if not self.first_command_seen:
                    self.first_answer_at = now
                self.first_command_seen = True
                self.last_command_at = now
                self._recover_if_failsafe()
            elif k == 0 and self.tally['duplicate_commands'] < self.zero_offers - 1:
                # The answer to a re-offer of sample 0, come after the clock started.
                self.tally['duplicate_commands'] += 1
            else:
                self.tally['stale_commands'] += 1
        elif self.started and not self.stepper.finished:
            if self.failsafe and k is not None and k >= self.stepper.k - RECOVERY_WINDOW:
                self._recover_if_failsafe()
            if k == self.stepper.k and self.pending_command is None and not self.failsafe:
                self.first_command_seen = True
                self.last_command_at = now
                self.pending_command = force
                self._step_while_ready(now)
            else:
                self._count_unused(k, stamp_ns)
        return self._take()

    def _count_unused(self, k: int | None, stamp_ns: int) -> None:
        """Count a lockstep command not used, by how it relates to the samples offered."""
        if k is None or k < 0 or k > self.stepper.k:
            self.tally['foreign_commands'] += 1
            self.last_foreign_ns = stamp_ns
        elif not self.failsafe and (k >= self.stepper.k - 1 or (
                k == 0 and self.tally['duplicate_commands'] < self.zero_offers - 1)):
            # The answer to a re-offer of sample 0 may come steps later: as harmless.
            self.tally['duplicate_commands'] += 1
        elif any(first <= k < end for first, end in self.passive_blocks):
            self.tally['late_commands'] += 1
        else:
            self.tally['stale_commands'] += 1

    def on_publishers(self, command_publishers: int, road_publishers: int) -> list:
        """Take the publishers matched now on the command and road topics; report extras."""
        for name, topic, count in (('command_publishers', self.force_topic,
                                    command_publishers),
                                   ('road_publishers', topics.ROAD, road_publishers)):
            if count > 1 and self.tally[name] <= 1:
                # Named as a bag names it: in the root namespace, whatever the car's.
                self._emit('extra_publishers', 'error', topic=topics.absolute(topic),
                           publishers=count,
                           reason='another node publishes on an input of this plant; the '
                           'run is not trusted')
            self.tally[name] = max(self.tally[name], count)
        return self._take()

    def on_recorder_ready(self, count: int = 1) -> None:
        """Count ``count`` recorders that have matched every topic."""
        self.recorders_ready += count

    def on_controller_named(self) -> None:
        """Take the graph's word that the controller's node name is known (and recorded)."""
        self.controller_named = True

    def on_tick(self, now: float, deadline: float | None = None) -> list:
        """
        Handle a tick of the node's loop: start, step in real time, or watch the inputs.

        ``deadline``: real time, the loop's deadline (s) this tick woke for; the step
        deadlines are counted from the one of the tick that took the controller's first
        answer to sample 0 (without deadlines: the period's the answer arrived in).
        """
        if self.done:
            return []
        if not self.started:
            self._gate_start(now)
            if self.started and self.realtime and deadline is not None:
                self.started_at = deadline
        elif self.awaiting_answer:
            self._await_first_answer(now, deadline)
        elif self.realtime:
            self._realtime_tick(now)
        elif self.failsafe:
            for _ in range(FAILSAFE_BATCH):
                if self.stepper.finished or not self._road_for_step(now):
                    break
                self.tally['passive_steps'] += 1
                self._note_passive(self.stepper.k)
                self._advance(PASSIVE_FORCE, now)
        elif self.pending_command is not None:
            self._step_while_ready(now)     # waiting for the road: the road watchdog
        else:
            self._watch_commands(now)
        return self._take()

    # -- start-up --------------------------------------------------------------------------
    def _gate_start(self, now: float) -> None:
        settings = self.settings
        subscribers, controllers = self.peers()
        named = self.controller_named or not settings.wait_for_controller_name
        if (self.stepper.road_ready() and self.recorders_ready >= settings.wait_for_recorders
                and subscribers >= settings.wait_for_subscribers and controllers >= 1
                and named):
            self._start(now)
        elif now - self.created_at > settings.startup_timeout:
            if controllers >= 1 and not named:
                # A run under no name, or under the name of a node that did not drive it,
                # would be scored as what it is not: ended, as a silent controller's is.
                self._emit('controller_unnamed', 'error',
                           topic=topics.absolute(self.force_topic),
                           waited_s=f'{settings.startup_timeout:g}', action='run ended',
                           reason='no controller_active event named the node publishing '
                           'the force (the graph learns it from ROS discovery)')
                self.aborted = True
                self.done = True
            elif self.stepper.road_ready():
                self._emit('startup_timeout', 'error', subscribers=subscribers,
                           controllers=controllers)
                self._start(now, passive=True)
                self._enter_failsafe('no controller at start')
            elif not self.road_warned:
                # Without a road the plant cannot step: say so, and keep waiting.
                self.road_warned = True
                self._emit('startup_timeout', 'error', reason='no road samples yet; is the '
                           'road node (or a player) running?')

    def _start(self, now: float, passive: bool = False) -> None:
        self.started = True
        # Real time with a controller: its setup may outlast the command timeout, and a
        # run whose clock ran meanwhile would be scored on a passive car.
        self.awaiting_answer = self.realtime and not passive
        self._emit('started', 'ok', mode=self.settings.mode, steps=self.stepper.steps,
                   **self.run_details, mass_schedule=self.stepper.car.mass.describe())
        self._offer_sample(now)
        self.last_command_at = self.started_at = now

    # -- the watchdogs ---------------------------------------------------------------------
    def _watch_commands(self, now: float) -> None:
        """Lockstep, no command pending: re-offer sample 0, end the run, or go passive."""
        if self.first_command_seen:
            # Measured from the last sample sent: only a new step restarts it.
            if now - self.sent_at > self.settings.command_timeout:
                self._enter_failsafe(f'no command for {self.settings.command_timeout:g} s')
        else:
            self._wait_for_first_answer(now)

    def _wait_for_first_answer(self, now: float) -> None:
        """Before any answer to sample 0: end the run at the startup timeout, or re-offer."""
        if now - self.started_at > self.settings.startup_timeout:
            self._end_without_answer()
        elif now - self.sent_at > RESEND_PERIOD:
            # Discovery may lag behind the match count: offer sample 0 again.
            self._offer_sample(now)

    def _await_first_answer(self, now: float, deadline: float | None) -> None:
        """Real time, started: start the clock at the first answer to sample 0, or wait."""
        if not self.first_command_seen:
            self._wait_for_first_answer(now)
            return
        self.awaiting_answer = False
        self.first_answer_wait = self.first_answer_at - self.started_at
        if deadline is None:
            # No loop deadlines given: the one of the period the answer came in, on the
            # grid of the first offer's.
            periods = math.floor(self.first_answer_wait / self.stats.period + 1e-6)
            deadline = self.started_at + periods * self.stats.period
        self.started_at = deadline
        self._realtime_tick(now)

    def _end_without_answer(self) -> None:
        """End the run: the controller never answered sample 0 with its stamp."""
        foreign = self.tally['foreign_commands']
        if foreign:
            arrived = (f'{foreign} commands stamped for no sample of this run, the last '
                       f'{self.last_foreign_ns} ns; stamp each command with the stamp of '
                       'the state it answers')
        else:
            arrived = 'no command at all'
        self._emit('controller_no_answer', 'error',
                   topic=topics.absolute(self.force_topic),
                   expected_stamp_ns=self.stepper.time_ns(), arrived=arrived,
                   waited_s=f'{self.settings.startup_timeout:g}', action='run ended')
        self.aborted = True
        self.done = True

    def _enter_failsafe(self, reason: str) -> None:
        self.failsafe = True
        self.tally['timeouts'] += 1
        self._emit('controller_timeout', 'error', reason=reason, action='passive force')

    def _note_passive(self, k: int) -> None:
        blocks = self.passive_blocks
        if blocks and blocks[-1][1] == k:
            blocks[-1][1] = k + 1
        else:
            blocks.append([k, k + 1])

    def _recover_if_failsafe(self) -> None:
        if self.failsafe:
            self.failsafe = False
            self._emit('controller_recovered', 'ok')

    def _road_for_step(self, now: float) -> bool:
        """Return True when the current step's road is there, or held after a road timeout."""
        if self.stepper.road_ready():
            self.road_wait_since = None
            if self.road_lost:
                self.road_lost = False
                self._emit('road_recovered', 'ok')
            return True
        if not self.road_lost:
            if self.road_wait_since is None:
                self.road_wait_since = now
            if now - self.road_wait_since <= self.settings.road_timeout:
                return False
            self.road_lost = True
            self._emit('road_timeout', 'error',
                       reason=f'no road samples for {self.settings.road_timeout:g} s',
                       action='flat road at the last height')
        self.stepper.hold_road()
        self.tally['road_held_steps'] += 1
        return True

    # -- stepping --------------------------------------------------------------------------
    def _step_while_ready(self, now: float) -> None:
        while (self.pending_command is not None and not self.stepper.finished
               and self._road_for_step(now)):
            command, self.pending_command = self.pending_command, None
            self._advance(command, now)

    def _realtime_tick(self, now: float) -> None:
        # Sim time follows the wall clock: do the step due now, and any the timer missed.
        behind = self.stats.steps_due(now, self.started_at, self.stepper.k)
        if behind <= 0:
            return
        if now - self.last_command_at > self.settings.command_timeout and not self.failsafe:
            self._enter_failsafe(f'no command for {self.settings.command_timeout:g} s')
        for _ in range(behind):
            if self.stepper.finished or not self._road_for_step(now):
                break
            if self.failsafe:
                self.tally['passive_steps'] += 1
                command = PASSIVE_FORCE
            else:
                command = self._command_for_step(now)
            self.stats.step_done(now, self.started_at, self.stepper.k)
            self._advance(command, now)
            if self.stepper.k % STATS_EVERY == 0 and not self.done:
                self._emit('realtime_stats', 'ok', **self.counts, **self._wait_details(),
                           **self.stats.summary(STATS_EVERY))

    def _command_for_step(self, now: float) -> float:
        """
        Real time: the command for the current step, held if its answer is late; counted.

        The plant never waits: without the answer to sample k at step k's deadline the
        latest command is held (zero-order hold). The miss is the controller's when sample
        k went out at least :data:`CONTROLLER_BUDGET` periods before; else the plant was
        late itself (a burst after a late wake) and the hold is counted apart.
        """
        k = self.stepper.k
        if self.answered_k >= k or not self.first_command_seen:
            return self.latest_command
        if now - self.sent_at >= CONTROLLER_BUDGET * self.stats.period:
            self.tally['controller_misses'] += 1
            if self.miss_reported_k is None or k - self.miss_reported_k >= MISS_REPORT_EVERY:
                self.miss_reported_k = k
                self._emit('controller_deadline_miss', 'warn', step=k,
                           misses=self.tally['controller_misses'],
                           held_from_ns=self.stepper.time_ns(self.answered_k),
                           held_force=self.latest_command,
                           action='last command held (zero-order hold)')
        else:
            self.tally['plant_held_commands'] += 1
        return self.latest_command

    def _advance(self, command: float, now: float) -> None:
        ns = self.stepper.time_ns()
        actuator = self.stepper.advance(command)
        # State first: the controller starts computing while the rest is published.
        self._offer_sample(now)
        self._out.append(Applied(ns, actuator.applied))
        tally = self.tally
        if actuator.saturated:
            if not tally['saturated']:
                self._emit('actuator_saturated', 'warn', ns, commanded=actuator.commanded)
            tally['saturated'] += 1
        if actuator.rejected:
            if not tally['rejected'] or tally['rejected'] % REJECTED_EVERY == 0:
                self._emit('command_rejected', 'error', ns, commanded=actuator.commanded,
                           count=tally['rejected'] + 1)
            tally['rejected'] += 1
        tally['clipped'] += actuator.clipped
        if self.stepper.finished:
            self._finish(now)

    def _finish(self, now: float) -> None:
        details = {**self.counts, **self._wait_details(), **self.stats.summary()}
        # Wall time from sample 0 to the last step: the loop's rate, seen by the plant.
        details['loop_seconds'] = f'{now - self.started_at:.6f}'
        self._emit('finished', 'ok', **details)
        self.done = True

    def _wait_details(self) -> dict[str, str]:
        """Real time: the s from the first offer of sample 0 to its answer, once answered."""
        wait = self.first_answer_wait
        return {} if wait is None else {'first_answer_wait_s': f'{wait:.6f}'}

    def _offer_sample(self, now: float) -> None:
        stepper = self.stepper
        clock = stepper.k % self.settings.clock_every == 0 or stepper.finished
        self._out.append(Sample(stepper.time_ns(), stepper.sample(), clock))
        self.sent_at = now
        self.zero_offers += stepper.k == 0

    # -- outputs ---------------------------------------------------------------------------
    def _emit(self, kind: str, level: str, at_ns: int | None = None, **details) -> None:
        self._out.append(self.event(kind, level, at_ns, **details))

    def _take(self) -> list:
        out, self._out = self._out, []
        return out
