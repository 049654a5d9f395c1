"""
The probe of ``suspension check-controller``: a stand-in plant that times a controller.

A :class:`Session` starts the user's controller as a node process (the graph's
:class:`~suspension_sim.app.processes.NodeProcess`, in the run's own ROS domain), and a
small node of this process offers it plant states on ``/suspension/state`` and collects its
answers on ``/suspension/force``, as the plant node does, with the topics, QoS and message
layouts of the contract module. The states come from the project's own quarter car
(:class:`~suspension_sim.stepper.PlantStepper`), closed over the controller's answers, so a
controller sees what it sees in a graph run; unlike the plant, the probe re-offers samples
on purpose, restarts the time line and changes the pacing, and records every offer and
answer with its wall time. What the records mean is :mod:`suspension_sim.app.conformance`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import signal
import time
from typing import Callable, Mapping, Sequence

from geometry_msgs.msg import WrenchStamped
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.logging import LoggingSeverity
from sensor_msgs.msg import JointState
from suspension_msgs_py import topics
from suspension_msgs_py.ros import convert, qos
from suspension_msgs_py.timebase import step_grid
from suspension_sim.app.conformance import RESEND_AFTER
from suspension_sim.app.external import ExternalController, ExternalWatch
from suspension_sim.app.processes import NodeProcess, stop_processes, STOP_WAIT
from suspension_sim.params import load_plant
from suspension_sim.roads import Road
from suspension_sim.stepper import PlantStepper
from suspension_sim.supervisor import RESEND_PERIOD

SPIN = 0.0005           # s wall: one wait of the executor for an answer
FIRST_ANSWER_WAIT = 15.0    # s wall: sample 0 is re-offered until answered, at most this long
# s wall: longer without an answer and a stretch ends as failed. Not a timed rule: on a
# machine loaded far beyond its cores a Python node stalled past 3 s (make test beside a
# second one and an experiment).
ANSWER_WAIT = 10.0
REALTIME_BATCH = 50      # answers taken at most per pass of the real-time loop
QUIET = 0.1             # s wall without answers that ends a stretch's tail
NAME_WAIT = 2.0         # s wall at most to learn the controller's node name
FOREIGN_ENOUGH = 3      # answers to sample 0's offers, all stamped wrong: no need to wait on


@dataclass
class Offer:
    """Sample ``k`` (stamp ``ns``) offered at wall time ``at``; ``again``: a re-offer."""

    k: int
    ns: int
    at: float
    again: bool = False
    body_velocity: float = 0.0
    resent: bool = False        # offered again after RESEND_AFTER s without an answer


@dataclass
class Answer:
    """A force (N) stamped ``ns`` received at wall time ``at``."""

    ns: int
    force: float
    at: float


@dataclass
class Stretch:
    """
    One run of offers and answers on one time line (it starts at sample 0).

    ``mode`` is lockstep (the next sample once the answer is in) or realtime (a sample
    every step of wall time, the latest answer held); ``error`` says why it ended early.
    """

    name: str
    mode: str
    step_ns: int
    offers: list[Offer] = field(default_factory=list)
    answers: list[Answer] = field(default_factory=list)
    error: str | None = None
    follows: bool = False       # a run before it on the same controller (a new time line)
    offered_at: dict[int, float] = field(default_factory=dict)  # stamp: its first offer
    answered: dict[int, int] = field(default_factory=dict)      # stamp: answers after it

    def take(self, answers: Sequence[Answer]) -> None:
        """Add answers as they arrive, counting those to samples already offered."""
        for answer in answers:
            self.answers.append(answer)
            if self.offered_at.get(answer.ns, math.inf) <= answer.at:
                self.answered[answer.ns] = self.answered.get(answer.ns, 0) + 1

    def first_answers(self) -> dict[int, Answer]:
        """Return the first answer to each sample, by stamp, that came after its offer."""
        offered = {}
        for offer in self.offers:
            offered.setdefault(offer.ns, offer.at)
        first: dict[int, Answer] = {}
        for answer in self.answers:
            if answer.ns in offered and answer.at >= offered[answer.ns]:
                first.setdefault(answer.ns, answer)
        return first


@dataclass
class Stop:
    """How the controller's process ended: status, the signal it was sent, wall s taken."""

    returncode: int | None
    signal: str | None
    seconds: float


class Probe:
    """This process's node: publishes states, keeps every answer with its wall time."""

    def __init__(self, context: Context) -> None:
        self.node = rclpy.create_node('controller_check', context=context)
        # Its controller_active event (ExternalWatch) is for a recorder, not the terminal.
        self.node.get_logger().set_level(LoggingSeverity.WARN)
        self.state_pub = self.node.create_publisher(JointState, topics.STATE, qos.DATA_QOS)
        self.force_sub = self.node.create_subscription(
            WrenchStamped, topics.FORCE, self._on_force, qos.DATA_QOS)
        self.answers: list[Answer] = []
        self._msg: JointState | None = None

    def _on_force(self, msg: WrenchStamped) -> None:
        ns, force = convert.force_from_msg(msg)
        self.answers.append(Answer(ns, force, time.monotonic()))

    def offer(self, stepper: PlantStepper) -> int:
        ns = stepper.time_ns()
        self._msg = convert.state_msg(stepper.sample(), ns, self._msg)
        self.state_pub.publish(self._msg)
        return ns

    def matched(self) -> bool:
        return (self.state_pub.get_subscription_count() >= 1
                and self.force_sub.get_publisher_count() >= 1)


class ControllerGone(Exception):
    """The controller's process exited while the probe waited for it."""


class Session:
    """
    One start of the user's controller: stretches offered to it, then a stop by SIGINT.

    ``rclpy`` runs in its own context here; the caller has put this process and its children
    into the run's ROS domain (:func:`~suspension_msgs_py.ros.domains.isolate_run`).
    """

    def __init__(self, controller: ExternalController, log_path: Path,
                 startup_timeout: float = 30.0) -> None:
        self.params = load_plant()
        self.process = NodeProcess('controller', list(controller.command), log_path)
        self.startup_timeout = startup_timeout
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.probe = Probe(self.context)
        self.executor.add_node(self.probe.node)
        self.watch = ExternalWatch(self.probe.node, controller)
        self.stretches: list[Stretch] = []
        self.error: str | None = None
        self.stop: Stop | None = None

    # -- life ------------------------------------------------------------------------------
    def start(self) -> bool:
        """Start the process and wait until it has matched both topics; False if it did not."""
        self.process.start()
        deadline = time.monotonic() + self.startup_timeout
        try:
            while not self.probe.matched():
                self._spin_until(lambda: False, min(time.monotonic() + 0.05, deadline))
                if time.monotonic() >= deadline:
                    self.error = (f'no node subscribed to {topics.STATE} and published on '
                                  f'{topics.FORCE} within {self.startup_timeout:g} s')
                    return False
            # Its name, for the report (discovery may name its node a little later).
            self._spin_until(lambda: self.watch.poll() or self.watch.found is not None,
                             time.monotonic() + NAME_WAIT)
        except ControllerGone as exc:
            self.error = str(exc)
            return False
        return True

    def interrupt(self) -> Stop:
        """SIGINT the controller's process group; SIGTERM and SIGKILL it if it stays."""
        started = time.monotonic()
        sent = None
        if self.process.running():
            self.process.signal(signal.SIGINT)
            sent = 'SIGINT'
            while self.process.running() and time.monotonic() - started < STOP_WAIT:
                time.sleep(0.02)
            if self.process.running():
                stop_processes({'controller': self.process}, first=())
                sent = self.process.stopped_with
        self.stop = Stop(self.process.returncode, sent, time.monotonic() - started)
        return self.stop

    def close(self) -> None:
        if self.process.running():
            stop_processes({'controller': self.process}, first=())
        self.executor.shutdown()
        self.probe.node.destroy_node()
        self.context.try_shutdown()

    # -- waiting ---------------------------------------------------------------------------
    def _spin_until(self, done: Callable[[], bool], deadline: float) -> bool:
        """Spin until ``done()`` or the wall ``deadline``; ControllerGone if the process ends."""
        while not done():
            if time.monotonic() >= deadline:
                return False
            if not self.process.running():
                raise ControllerGone(f'the controller exited with status '
                                     f'{self.process.returncode}')
            self.executor.spin_once(timeout_sec=SPIN)
        return True

    def _answers_to(self, stretch: Stretch, ns: int) -> int:
        self._collect(stretch)
        return stretch.answered.get(ns, 0)

    def _collect(self, stretch: Stretch) -> None:
        if self.probe.answers:
            stretch.take(self.probe.answers)
            self.probe.answers.clear()

    def _begin(self, name: str, mode: str) -> Stretch:
        # Answers still on their way from the stretch before belong to it, not to this one:
        # wait until none with a new stamp has come for QUIET s (a controller behind in
        # real time catches up; a real-time one repeats its last answer at its own rate).
        if self.stretches:
            before = self.stretches[-1]
            give_up = time.monotonic() + ANSWER_WAIT
            try:
                while time.monotonic() < give_up:
                    stamps = len({a.ns for a in before.answers})
                    self._spin_until(lambda: False, time.monotonic() + QUIET)
                    self._collect(before)
                    if len({a.ns for a in before.answers}) == stamps:
                        break
            except ControllerGone:
                pass    # the stretch's first wait says so
        self.probe.answers.clear()
        stretch = Stretch(name, mode, round(self.params.step * 1e9),
                          follows=bool(self.stretches))
        self.stretches.append(stretch)
        return stretch

    def _stepper(self, road: Road, steps: int,
                 state: Sequence[float] | None = None) -> PlantStepper:
        stepper = PlantStepper(self.params, self.params.mass_schedule(None),
                               steps * self.params.step)
        if state is not None:
            stepper.state = tuple(float(x) for x in state)
        self._feed(stepper, road, 0)
        return stepper

    def _feed(self, stepper: PlantStepper, road: Road, k: int) -> None:
        stepper.add_road(step_grid(k, self.params.substeps)[0],
                         *stepper.car.road_samples(road, k))

    def _offer(self, stretch: Stretch, stepper: PlantStepper, again: bool = False,
               resent: bool = False) -> None:
        ns = self.probe.offer(stepper)
        now = time.monotonic()
        stretch.offers.append(Offer(stepper.k, ns, now, again, stepper.sample().body_velocity,
                                    resent))
        stretch.offered_at.setdefault(ns, now)

    # -- stretches -------------------------------------------------------------------------
    def lockstep(self, name: str, road: Road, steps: int,
                 reoffers: Mapping[int, int] | None = None,
                 state: Sequence[float] | None = None) -> Stretch:
        """
        Offer ``steps`` samples one by one, each once the answer to the one before is in.

        Sample 0 is offered again every 0.25 s until answered, as the plant does;
        ``reoffers[k]`` more offers of sample k follow its first answer (each to be
        answered). The car integrates each step with the first answer (a non-finite one as
        the passive force, as the plant does). ``state``: the car's state at sample 0.
        """
        stretch = self._begin(name, 'lockstep')
        stepper = self._stepper(road, steps, state)
        reoffers = dict(reoffers or {})
        try:
            for k in range(steps + 1):
                if not self._first_answer(stretch, stepper):
                    break
                for _ in range(reoffers.get(k, 0)):
                    wanted = self._answers_to(stretch, stepper.time_ns()) + 1
                    self._offer(stretch, stepper, again=True)
                    if not self._await_answers(stretch, stepper, wanted):
                        stretch.error = (f'the re-offer of sample {k} was not answered in '
                                         f'{ANSWER_WAIT:g} s')
                        break
                if stretch.error or k == steps:
                    break
                force = stretch.first_answers()[stepper.time_ns()].force
                stepper.advance(force if math.isfinite(force) else topics.PASSIVE_FORCE)
                self._feed(stepper, road, k + 1)
        except ControllerGone as exc:
            stretch.error = str(exc)
        self._collect(stretch)
        return stretch

    def _await_answers(self, stretch: Stretch, stepper: PlantStepper, wanted: int) -> bool:
        """Wait up to ANSWER_WAIT for ``wanted`` answers to the current sample, resending it."""
        ns = stepper.time_ns()
        give_up = time.monotonic() + ANSWER_WAIT
        while not self._spin_until(lambda: self._answers_to(stretch, ns) >= wanted,
                                   min(time.monotonic() + RESEND_AFTER, give_up)):
            if time.monotonic() >= give_up:
                return False
            # One answer more suffices, whichever offer it answers: lost was the state or
            # the answer. A correct law answers the resend with the force it sent (once).
            self._offer(stretch, stepper, again=True, resent=True)
        return True

    def _first_answer(self, stretch: Stretch, stepper: PlantStepper) -> bool:
        """Offer the current sample and wait for its answer (sample 0: re-offered)."""
        ns = stepper.time_ns()
        self._offer(stretch, stepper)
        if stepper.k > 0:
            if self._await_answers(stretch, stepper, 1):
                return True
            stretch.error = f'no answer to sample {stepper.k} in {ANSWER_WAIT:g} s'
            return False
        give_up = time.monotonic() + FIRST_ANSWER_WAIT
        while time.monotonic() < give_up:
            if self._spin_until(lambda: self._answers_to(stretch, ns) >= 1,
                                min(time.monotonic() + RESEND_PERIOD, give_up)):
                return True
            wrong = [a for a in stretch.answers if a.ns != ns]
            if len(wrong) >= FOREIGN_ENOUGH and len(stretch.offers) >= FOREIGN_ENOUGH:
                break
            self._offer(stretch, stepper, again=True)
        stretch.error = f'no answer stamped {ns} ns (sample 0) to {len(stretch.offers)} offers'
        return False

    def realtime(self, name: str, road: Road, steps: int) -> Stretch:
        """
        Offer a sample every step of wall time for ``steps`` steps, the latest answer held.

        As the plant in real time: the steps due by the wall clock are integrated, each
        with the latest answer to a sample offered, and each sample is offered.
        """
        stretch = self._begin(name, 'realtime')
        stepper = self._stepper(road, steps)
        step = self.params.step
        held = topics.PASSIVE_FORCE
        used = 0
        started = time.monotonic()
        self._offer(stretch, stepper)
        try:
            while not stepper.finished:
                self._spin_until(lambda: False, time.monotonic() + SPIN)
                for _ in range(REALTIME_BATCH):
                    # Take every answer queued, not one per pass: the probe must not lag.
                    waiting = len(self.probe.answers)
                    self.executor.spin_once(timeout_sec=0.0)
                    if len(self.probe.answers) == waiting:
                        break
                self._collect(stretch)
                newest = stepper.time_ns()
                for answer in stretch.answers[used:]:
                    if 0 <= answer.ns <= newest and math.isfinite(answer.force):
                        held = answer.force
                used = len(stretch.answers)
                due = min(int((time.monotonic() - started) / step), stepper.steps)
                while stepper.k < due:
                    stepper.advance(held)
                    self._feed(stepper, road, stepper.k)
                    self._offer(stretch, stepper)
        except ControllerGone as exc:
            stretch.error = str(exc)
        self._collect(stretch)
        return stretch
