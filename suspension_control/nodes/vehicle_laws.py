"""
A vehicle law in the model runner: one law over every actuator, from the whole sample.

:func:`vehicle_context` builds a law's :class:`~suspension_control.vehicle.VehicleContext`
from a model's parameters (its linear model at the nominal, lowest and highest sprung mass,
its limits and its tracks' delays); :class:`VehicleLoop` runs the law at the control
loop's rate, hands a law with preview the first track's road ahead and holds the forces in
between. :func:`vehicle_loop` builds both for the members of a run or a batch.

No ROS here: the in-process runner (:mod:`suspension_sim.evaluation.model_run`, through
:mod:`suspension_sim.evaluation.vehicle_laws`) and the controller node
(:mod:`suspension_control.nodes.corner_control`) share these.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from suspension_control.base import GainError
from suspension_control.estimators import load_loop, LoopSettings
from suspension_control.preview import RoadAhead
from suspension_control.vehicle import LinearVehicle, VehicleContext
from suspension_control.vehicle_registry import (is_vehicle_law, load_vehicle_gains,
                                                 vehicle_law_class)
from suspension_sim.models import half_car_linear
from suspension_sim.models.base import VehicleModel

__all__ = ['is_vehicle_law', 'vehicle_context', 'vehicle_loop', 'VehicleLoop']

#: Each model's linearisation: (matrices at a mass, state names, states from channels).
LINEARISATIONS = {
    'half_car': (half_car_linear.linear_half_car, half_car_linear.STATES,
                 half_car_linear.STATE_CHANNELS),
}


def linear_vehicle(matrices: Mapping[str, Any]) -> LinearVehicle:
    """Return the law's view of a model's linear matrices."""
    return LinearVehicle(matrices['a'], matrices['b'], matrices['e'],
                         (matrices['comfort_c'], matrices['comfort_d']), matrices['travel'],
                         matrices['tire'])


def vehicle_context(model: type[VehicleModel], params, delays: Sequence[float]) -> VehicleContext:
    """
    Return a vehicle law's context of one member: ``params`` of ``model``, its track delays (s).

    A ValueError names a model with no linear model for the vehicle laws.
    """
    if model.NAME not in LINEARISATIONS:
        raise ValueError(f'{model.NAME} has no linear model for the vehicle laws (models: '
                         f'{", ".join(LINEARISATIONS)})')
    linearise, states, state_channels = LINEARISATIONS[model.NAME]
    masses = (params.sprung_mass, params.sprung_mass_min, params.sprung_mass_max)
    models = [linear_vehicle(linearise(params, mass)) for mass in masses]
    corners = model.corners(params)
    return VehicleContext(
        tuple(model.CHANNELS), tuple(states), state_channels, models[0], models[1], models[2],
        tuple(float(m) for m in masses), tuple(model.ACTUATORS),
        tuple(float(c.suspension.actuator_force_limit) for c in corners),
        tuple(float(c.suspension.travel_limit) for c in corners), float(params.step),
        tuple(f'{c.prefix}road_height' for c in corners), tuple(float(d) for d in delays))


class VehicleLoop:
    """
    A vehicle law at the loop's rate: a new force per actuator every ``divider`` samples.

    Parameters
    ----------
    law : VehicleController
        The configured law (of one member or a batch).
    divider : int
        Plant samples per update; the forces are held in between.
    step : float
        The plant's sample period (s).

    """

    def __init__(self, law, divider: int, step: float) -> None:
        self.law = law
        self.divider = divider
        self.period = divider * step
        self.preview = law.preview_steps()
        #: The first track's road ahead (a RoadAhead), for a law with preview.
        self.road: RoadAhead | None = None
        self.forces = (0.0,) * len(law.context.actuators)

    def update(self, k: int, t: float, values: Sequence[Any]) -> tuple:
        """Return one force (N) per actuator for plant sample ``k`` at ``t`` (s)."""
        if k % self.divider:
            return self.forces
        if self.preview:
            self.law.road_ahead = self.road.ahead(k, self.preview)
        self.forces = self.law.update(t, self.period, values)
        return self.forces


def vehicle_loop(controller: str, model: type[VehicleModel], params_of_members: Sequence,
                 gains_of_members: Sequence, delays_of_members: Sequence,
                 loop: LoopSettings | None, batch: bool) -> VehicleLoop:
    """
    Return the loop of vehicle law ``controller`` over the members.

    Each member's gains are the law's defaults with its overrides (one mapping, or None);
    the loop's rate is ``loop``'s (default ``controllers.yaml``'s); the law reads the
    model's true channels (its measurement mode must be ideal).
    """
    law_class = vehicle_law_class(controller)
    defaults = load_vehicle_gains(controller)
    step = params_of_members[0].step
    loop = loop or load_loop(step)
    if loop.mode(controller) != 'ideal':
        raise GainError(f"{controller}: a vehicle law reads the model's true channels; "
                        f'its measurement mode cannot be {loop.mode(controller)!r}')
    contexts, gains = [], []
    for params, overrides, delays in zip(params_of_members, gains_of_members,
                                         delays_of_members):
        if overrides is not None and not isinstance(overrides, Mapping):
            raise ValueError(f'{controller}: one law runs every actuator, so its gains are '
                             'one mapping (not one per corner)')
        contexts.append(vehicle_context(model, params, delays))
        gains.append({**defaults, **(overrides or {})})
    law = law_class()
    try:
        if batch:
            law.configure_batch(gains, contexts)
        else:
            law.configure(gains[0], contexts[0])
    except GainError as exc:
        raise GainError(f'{law_class.NAME} cannot run on the {model.NAME}: {exc}') from None
    return VehicleLoop(law, loop.divider, step)
