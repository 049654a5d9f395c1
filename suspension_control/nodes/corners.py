"""
Decentralised control of any vehicle model: one quarter-car law per corner.

Each corner of a model (:meth:`~suspension_sim.models.base.VehicleModel.corners`) is seen as
a quarter car: its lever-rule share of the sprung mass on its own suspension, wheel and
tire. :func:`corner_context` is that quarter car's
:class:`~suspension_control.base.PlantContext`; :class:`CornerView` reads the corner's
quarter-car :class:`~suspension_control.measurement.Measurement` from the model's channels
(``front_body_position``, ... ``front_road_height``); :func:`corner_laws` runs one
instance of a registered law per corner, each in its own
:class:`~suspension_control.estimators.ControlLoop`, unchanged. For the quarter car (one
corner, unprefixed channels, share 1) the corner is the quarter car itself.

No ROS here: the in-process runner (:mod:`suspension_sim.evaluation.model_run`, through
:mod:`suspension_sim.evaluation.corners`) and the controller node
(:mod:`suspension_control.nodes.corner_control`) share these, and so the laws per corner.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from suspension_control.base import GainError, PlantContext
from suspension_control.estimators import ControlLoop, load_loop, LoopSettings
from suspension_control.measurement import MEASURED, Measurement
from suspension_control.registry import (controller_class, create_controller,
                                         create_controller_batch, load_gains)
from suspension_sim.models.base import Corner

#: The gain that is a sprung-mass estimate (M_bar, kg): per corner it is the corner's
#: nominal share of the mass, as ``controllers.yaml`` sets it to the quarter car's.
MASS_GAIN = 'mass_estimate'


def corner_context(corner: Corner, params) -> PlantContext:
    """
    Return the quarter-car context of one corner of a member with ``params``.

    The masses are the corner's share of the model's nominal, lowest and highest sprung
    mass; the suspension, wheel, tire, actuator limit and travel are the corner's own.
    """
    share, s = corner.mass_share, corner.suspension
    return PlantContext(
        share * params.sprung_mass, share * params.sprung_mass_min,
        share * params.sprung_mass_max, s.actuator_force_limit, params.step, s.spring_linear,
        0.5 * (s.damping_extension + s.damping_compression), s.unsprung_mass,
        s.tire_stiffness, s.tire_damping, s.travel_limit)


def corner_gains(defaults: Mapping[str, Any], context: PlantContext,
                 overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """
    Return a corner's gains: ``defaults``, the corner's own mass estimate, then ``overrides``.

    ``defaults`` are a law's gains of ``controllers.yaml``, the quarter car's: all but the
    mass estimate are kept (the others are per unit mass or per unit of a law's signals).
    """
    gains = dict(defaults)
    if MASS_GAIN in gains:
        gains[MASS_GAIN] = context.mass_nominal
    gains.update(overrides or {})
    return gains


class CornerView:
    """
    The quarter-car measurement of one corner, read from the model's channels.

    Parameters
    ----------
    channels : sequence of str
        The model's channels (:attr:`~suspension_sim.models.base.VehicleModel.CHANNELS`).
    corner : Corner
        The corner: its channels are ``corner.prefix`` + the quarter car's names.

    """

    def __init__(self, channels: Sequence[str], corner: Corner) -> None:
        wanted = [name for name in MEASURED if name != 'deflection_rate']
        missing = [corner.prefix + name for name in wanted
                   if corner.prefix + name not in channels]
        if missing:
            raise ValueError(f'corner {corner.name!r}: the model has no channel '
                             f'{", ".join(missing)}')
        self.index = {name: channels.index(corner.prefix + name) for name in wanted}
        self.body_velocity = self.index['body_velocity']
        self.wheel_velocity = self.index['wheel_velocity']

    def travel_rate(self, values: Sequence):
        """Return the corner's d' = body corner's minus wheel's velocity (m/s)."""
        return values[self.body_velocity] - values[self.wheel_velocity]

    def measurement(self, values: Sequence) -> Measurement:
        """Return the corner's :class:`Measurement` from one sample of every channel."""
        return Measurement(deflection_rate=self.travel_rate(values),
                           **{name: values[i] for name, i in self.index.items()})


def corner_laws(controller: str, corners_of_members: Sequence[Sequence[Corner]],
                params_of_members: Sequence, gains_of_members: Sequence,
                loop: LoopSettings | None = None, batch: bool = False) -> list[ControlLoop]:
    """
    Return one control loop per corner, each running its own instance of ``controller``.

    Parameters
    ----------
    controller : str
        A registered law; every corner runs it on its own quarter car.
    corners_of_members : sequence of sequences of Corner
        Each member's corners (one member for a single run).
    params_of_members : sequence
        Each member's model parameters (for :func:`corner_context`).
    gains_of_members : sequence
        Each member's gains over each corner's defaults (:func:`corner_gains`): None, one
        mapping for every corner, or one mapping per corner.
    loop : LoopSettings, optional
        The loop of every corner; default ``controllers.yaml``'s ``loop`` section.
    batch : bool
        Build each corner's law as a batch over the members (``(N,)`` arrays).

    """
    law_class = controller_class(controller)  # an unknown name lists the known ones
    defaults = load_gains(controller)
    count = len(corners_of_members[0])
    per_corner = [_per_corner(gains, count) for gains in gains_of_members]
    step = params_of_members[0].step
    loop = loop or load_loop(step)
    loops = []
    for i in range(count):
        contexts = [corner_context(corners[i], p)
                    for corners, p in zip(corners_of_members, params_of_members)]
        name = corners_of_members[0][i].name
        try:
            member_gains = [corner_gains(defaults, c, overrides[i])
                            for c, overrides in zip(contexts, per_corner)]
            if batch:
                law = create_controller_batch(controller, member_gains, contexts)
                loops.append(ControlLoop(law, [loop] * len(contexts), step))
            else:
                law = create_controller(controller, member_gains[0], contexts[0])
                loops.append(ControlLoop(law, loop, step))
        except GainError as exc:
            raise GainError(f'{law_class.NAME} cannot run on the {name} corner: {exc}') \
                from None
    return loops


def _per_corner(gains, count: int) -> list[Mapping[str, Any] | None]:
    """Return the gain overrides of each of ``count`` corners."""
    if gains is None or isinstance(gains, Mapping):
        return [gains] * count
    gains = list(gains)
    if len(gains) != count:
        raise ValueError(f'{len(gains)} gain sets for {count} corners')
    return gains
