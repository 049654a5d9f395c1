"""
Any vehicle model as a step-by-step process fed by asynchronous inputs (no ROS).

:class:`ModelStepper` is :class:`~suspension_sim.stepper.PlantStepper` for a model of
:mod:`suspension_sim.models` with several actuators and road tracks (the half car): the
same interface, so that :class:`~suspension_sim.supervisor.PlantSupervisor` drives either,
with one force per actuator where the quarter car has one force, and one road sample per
track at each grid instant. It measures and integrates with the arithmetic of
:func:`suspension_sim.evaluation.model_run.run_model`'s loop (the model's ``outputs``, one
:class:`~suspension_sim.models.actuator.Actuator` per actuator, the one RK4 of
:func:`~suspension_sim.models.integrate.rk4_step`), so a lockstep graph of the model
reproduces the in-process run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from suspension_msgs_py.timebase import NS_PER_S, step_grid
from suspension_sim.models.actuator import Actuator
from suspension_sim.models.base import VehicleModel
from suspension_sim.models.integrate import rk4_step
from suspension_sim.params import MassSchedule
from suspension_sim.stepper import StepClock


@dataclass(frozen=True)
class ModelSample:
    """The model's channels (:attr:`VehicleModel.CHANNELS`, SI units) at sim time ``t`` (s)."""

    t: float
    values: tuple


@dataclass(frozen=True)
class ForcesCommand:
    """
    What the actuators did with one command each (N), as the plant's supervisor counts it.

    ``commanded`` and ``applied`` hold one force per actuator; ``saturated`` and
    ``rejected`` say that at least one actuator saturated or rejected its command;
    ``clipped`` counts the actuators that clipped it (a semi-active damper).
    """

    commanded: tuple
    applied: tuple
    saturated: bool
    rejected: bool
    clipped: int


@dataclass(frozen=True)
class MassOnly:
    """What the supervisor reads of a plant's car: its mass schedule."""

    mass: MassSchedule


class ModelStepper(StepClock):
    """
    Step-by-step vehicle model.

    Parameters
    ----------
    model : VehicleModel subclass
        The model (its states, actuators, tracks and channels).
    params
        The model's parameters; ``step`` must be a whole number of nanoseconds divisible by
        ``2 * substeps``.
    mass : MassSchedule
        Sprung-mass schedule, within the model's bounds.
    duration : float
        Sim time (s) at which the run ends: the last sample is at ``steps * step``.

    """

    def __init__(self, model: type[VehicleModel], params, mass: MassSchedule,
                 duration: float) -> None:
        low, high = mass.extremes
        if low < params.sprung_mass_min or high > params.sprung_mass_max:
            raise ValueError(f'mass schedule {mass.describe()} outside '
                             f'[{params.sprung_mass_min:g}, {params.sprung_mass_max:g}] kg')
        self.model = model
        self.params = params
        self.car = MassOnly(mass)
        self.mass = mass
        self.step_ns = int(round(params.step * NS_PER_S))
        if abs(self.step_ns / NS_PER_S - params.step) > 1e-15 or \
                self.step_ns % (2 * params.substeps):
            raise ValueError(f'step {params.step!r} s is not a whole number of nanoseconds '
                             f'divisible by 2 x substeps ({params.substeps})')
        self.grid_ns = self.step_ns // (2 * params.substeps)
        self.steps = int(round(duration / params.step))
        self.k = 0
        self.state = model.rest()
        self.actuators = [Actuator(s) for s in model.actuator_settings(params)]
        self.held = tuple(actuator.held for actuator in self.actuators)
        # Each corner's travel rate d' = body corner's minus wheel's velocity, from the
        # channels: what a semi-active damper reads (as run_model's corner views).
        self._rates = [(model.CHANNELS.index(c.prefix + 'body_velocity'),
                        model.CHANNELS.index(c.prefix + 'wheel_velocity'))
                       for c in model.corners(params)]
        #: Grid index -> one ``(height, velocity)`` pair per track (m, m/s).
        self._road: dict[int, tuple] = {}
        self._sample: ModelSample | None = None

    # -- road ------------------------------------------------------------------------------
    def add_road(self, first_index: int, heights: Sequence[Sequence[float]],
                 velocities: Sequence[Sequence[float]]) -> None:
        """
        Store road samples at grid indices ``first_index, first_index + 1, ...``.

        ``heights[i]`` and ``velocities[i]`` are track ``i``'s (:attr:`VehicleModel.TRACKS`
        order), all of one length.
        """
        if len(heights) != len(self.model.TRACKS) or len(velocities) != len(heights):
            raise ValueError(f'{len(heights)} road tracks for the {len(self.model.TRACKS)} '
                             f'of {self.model.NAME}')
        needed = step_grid(self.k, self.params.substeps)[0]
        for offset, pairs in enumerate(zip(*(zip(h, v) for h, v in zip(heights, velocities)))):
            index = first_index + offset
            if index >= needed:
                self._road[index] = pairs

    def _road_samples(self) -> dict[int, tuple]:
        return self._road

    def hold_road(self) -> int:
        """
        Fill the current step's missing road samples: every track's last height, at rest.

        Returns the number of grid instants filled in.
        """
        grid = step_grid(self.k, self.params.substeps)
        held = tuple((height, 0.0) for height, _ in self._road[grid[0]])
        filled = 0
        for i in grid:
            if i not in self._road:
                self._road[i] = held
                filled += 1
        return filled

    # -- stepping --------------------------------------------------------------------------
    def sample(self) -> ModelSample:
        """Return the model's channels at the current step (needs :meth:`sample_ready`)."""
        first = step_grid(self.k, self.params.substeps)[0]
        t = self.t
        values = self.model.outputs(self.state, self.held, self._road[first], self.params,
                                    self.mass(t))
        self._sample = ModelSample(t, values)
        return self._sample

    def advance(self, command) -> ForcesCommand:
        """
        Pass one command per actuator (or one for all) through the actuators and step.

        Needs :meth:`road_ready`.
        """
        if self.finished:
            raise RuntimeError('the run has finished')
        count = len(self.actuators)
        commands = (command,) * count if isinstance(command, (int, float)) else tuple(command)
        if len(commands) != count:
            raise ValueError(f'{len(commands)} forces for the {count} actuators of '
                             f'{self.model.NAME}')
        sample = self._sample if self._sample is not None and self._sample.t == self.t \
            else self.sample()
        values = sample.values
        results = [actuator.apply(c, travel_rate=values[body] - values[wheel])
                   for actuator, c, (body, wheel) in zip(self.actuators, commands, self._rates)]
        applied = tuple(r.applied for r in results)
        grid = step_grid(self.k, self.params.substeps)
        stages = [self._road[i] for i in grid]
        self.state = rk4_step(self.model.dynamics, self.state, self.t, self.params.step,
                              self.params.substeps, applied, stages, self.mass, self.params)
        self.held = applied
        for i in grid[:-1]:
            del self._road[i]
        self.k += 1
        return ForcesCommand(tuple(r.commanded for r in results), applied,
                             any(r.saturated for r in results),
                             any(r.rejected for r in results),
                             sum(bool(r.clipped) for r in results))
