"""
The plant as a step-by-step process fed by asynchronous inputs (no ROS).

:class:`PlantStepper` holds the quarter car, its state and step index, and a buffer of road
samples indexed on the road grid (:func:`~suspension_msgs_py.timebase.step_grid`). A node
hands it road chunks and force commands as they arrive; it says when step ``k`` can be
integrated and does it with exactly the arithmetic of
:func:`suspension_sim.evaluation.simulate.run`, so a lockstep graph reproduces the in-process
run.
"""

from __future__ import annotations

from typing import Any, Sequence

from suspension_msgs_py.timebase import NS_PER_S, step_grid
from suspension_sim.params import MassSchedule, PlantParams
from suspension_sim.plant import Actuator, ForceCommand, PlantSample, QuarterCar, REST


class StepClock:
    """
    The sim time of a stepper at step ``k`` of ``step_ns`` ns, for ``steps`` steps.

    A base of :class:`PlantStepper` and of the model's stepper
    (:class:`~suspension_sim.model_stepper.ModelStepper`): one timeline for any model.
    """

    k: int
    steps: int
    step_ns: int
    params: Any         # the model's parameters: their ``step`` (s)

    def time_ns(self, k: int | None = None) -> int:
        """Sim time of sample ``k`` (default: the current one) in integer nanoseconds."""
        return (self.k if k is None else k) * self.step_ns

    def index_of(self, ns: int) -> int | None:
        """Step index of a stamp, or None if the stamp is not on a step."""
        k, rest = divmod(ns, self.step_ns)
        return k if rest == 0 else None

    @property
    def t(self) -> float:
        """Sim time of the current sample (s)."""
        return self.k * self.params.step

    @property
    def finished(self) -> bool:
        """Whether every step has been made."""
        return self.k >= self.steps

    def road_ready(self, k: int | None = None) -> bool:
        """Return True when every road sample step ``k`` needs has arrived."""
        grid = step_grid(self.k if k is None else k, self.params.substeps)
        return all(i in self._road_samples() for i in grid)

    def sample_ready(self) -> bool:
        """Return True when the current sample can be measured (its road sample is in)."""
        return step_grid(self.k, self.params.substeps)[0] in self._road_samples()

    def _road_samples(self):
        """Return the road samples received, keyed by grid index."""
        raise NotImplementedError


class PlantStepper(StepClock):
    """
    Step-by-step quarter car.

    Parameters
    ----------
    params : PlantParams
        Plant parameters; ``step`` must be a whole number of nanoseconds divisible by
        ``2 * substeps`` so that every grid instant has an exact integer-ns stamp.
    mass : MassSchedule
        Sprung-mass schedule.
    duration : float
        Sim time (s) at which the run ends: the last sample is at ``steps * step``.

    """

    def __init__(self, params: PlantParams, mass: MassSchedule, duration: float) -> None:
        self.car = QuarterCar(params, mass)
        self.params = params
        self.step_ns = int(round(params.step * NS_PER_S))
        if abs(self.step_ns / NS_PER_S - params.step) > 1e-15 or \
                self.step_ns % (2 * params.substeps):
            raise ValueError(f'step {params.step!r} s is not a whole number of nanoseconds '
                             f'divisible by 2 x substeps ({params.substeps})')
        self.grid_ns = self.step_ns // (2 * params.substeps)
        self.steps = int(round(duration / params.step))
        self.k = 0
        self.state = REST
        self.held_force = 0.0
        self.actuator = Actuator(params)
        self._heights: dict[int, float] = {}
        self._velocities: dict[int, float] = {}

    @property
    def travel_rate(self) -> float:
        """Return x_c' - x_w' (m/s) now: what a semi-active damper's force depends on."""
        return self.state[1] - self.state[3]

    # -- road ------------------------------------------------------------------------------
    def add_road(self, first_index: int, heights: Sequence[float],
                 velocities: Sequence[float]) -> None:
        """Store road samples at grid indices ``first_index, first_index + 1, ...``."""
        needed = step_grid(self.k, self.params.substeps)[0]
        for offset, (height, velocity) in enumerate(zip(heights, velocities)):
            index = first_index + offset
            if index >= needed:
                self._heights[index] = height
                self._velocities[index] = velocity

    def _road_samples(self) -> dict[int, float]:
        return self._heights

    def hold_road(self) -> int:
        """
        Fill the current step's missing road samples: the last height, zero velocity.

        The fail-safe when the road stops arriving: the car goes on over a flat road at the
        height it was at. Returns the number of samples filled in.
        """
        grid = step_grid(self.k, self.params.substeps)
        height = self._heights[grid[0]]
        filled = 0
        for i in grid:
            if i not in self._heights:
                self._heights[i] = height
                self._velocities[i] = 0.0
                filled += 1
        return filled

    # -- stepping --------------------------------------------------------------------------
    def sample(self) -> PlantSample:
        """Return the measurement at the current step (needs :meth:`sample_ready`)."""
        first = step_grid(self.k, self.params.substeps)[0]
        return self.car.sample(self.t, self.state, self.held_force, self._heights[first],
                               self._velocities[first])

    def advance(self, command: float) -> ForceCommand:
        """
        Pass ``command`` through the actuator and integrate the current step.

        Needs :meth:`road_ready`.
        """
        if self.finished:
            raise RuntimeError('the run has finished')
        actuator = self.actuator.apply(command, travel_rate=self.travel_rate)
        grid = step_grid(self.k, self.params.substeps)
        heights = [self._heights[i] for i in grid]
        velocities = [self._velocities[i] for i in grid]
        self.state = self.car.step(self.state, self.k * self.params.step, actuator.applied,
                                   heights, velocities)
        self.held_force = actuator.applied
        for i in grid[:-1]:
            del self._heights[i]
            del self._velocities[i]
        self.k += 1
        return actuator
