"""
The controller node's laws for a model with several corners: one quarter-car law per corner.

:class:`CornerControl` builds the laws of :func:`~suspension_control.nodes.corners.corner_laws`
for a model of :mod:`suspension_sim.models` (the half car) exactly as the in-process runner
(:func:`suspension_sim.evaluation.model_run.run_model`) does: each corner's own quarter-car
context and mass estimate, the law's gains of ``controllers.yaml`` with the node's
parameters over them, the node's loop. It answers one state message (the model's channels)
with one force per actuator, each corner's law reading its corner's measurement at the
sample time ``k * step`` of the runner. :class:`VehicleControl` does the same for a vehicle
law (one law over every actuator, :mod:`~suspension_control.nodes.vehicle_laws`).
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from suspension_control.estimators import LoopSettings
from suspension_control.nodes.corners import corner_laws, CornerView, MASS_GAIN
from suspension_control.nodes.vehicle_laws import vehicle_loop
from suspension_sim.models.base import VehicleModel


class CornerControl:
    """
    One law per corner of ``model``, with ``params`` (the model's parameters).

    ``gains`` are the node's validated gains of ``controller`` (its ``<law>.<gain>``
    parameters): every corner runs them, but for the mass estimate, which is each corner's
    nominal share of the sprung mass (:func:`~suspension_control.nodes.corners.corner_gains`).
    A GainError names the corner a law cannot run on.
    """

    def __init__(self, model: type[VehicleModel], params, controller: str,
                 gains: Mapping[str, Any], loop: LoopSettings) -> None:
        corners = model.corners(params)
        overrides = {name: value for name, value in gains.items() if name != MASS_GAIN}
        self.model = model
        self.step = params.step
        self.loops = corner_laws(controller, [corners], [params], [overrides], loop)
        self.views = [CornerView(model.CHANNELS, corner) for corner in corners]
        self.preview = any(loop.preview for loop in self.loops)

    @property
    def faults(self) -> int:
        """Return the faults of every corner's law so far."""
        return sum(loop.law.faults for loop in self.loops)

    @property
    def last_fault(self) -> str:
        """Return the latest fault's reason, of the first corner that had one."""
        return next((loop.law.last_fault for loop in self.loops if loop.law.faults), '')

    def update(self, k: int, values: Sequence[float]) -> tuple[float, ...]:
        """Return each actuator's force (N) for plant sample ``k`` of the model's channels."""
        t = k * self.step
        return tuple(loop.update(k, t, view.measurement(values))
                     for loop, view in zip(self.loops, self.views))

    def deactivate(self) -> None:
        """Tell every corner's law it no longer runs."""
        for loop in self.loops:
            loop.law.deactivate()


class VehicleControl:
    """
    One vehicle law over every actuator of ``model`` (the half car's ``vehicle_lqr``).

    Built as the in-process runner builds it (:func:`~.vehicle_laws.vehicle_loop`): the
    law's gains of ``vehicle_controllers.yaml``, the node's loop rate; it reads the model's
    channels of the state message at ``t = k * step``. The tracks' delays are only read by a
    law with preview, which the node refuses: they are given as 0 s.
    """

    def __init__(self, model: type[VehicleModel], params, controller: str,
                 loop: LoopSettings) -> None:
        delays = (0.0,) * len(model.TRACKS)
        self.loop = vehicle_loop(controller, model, [params], [None], [delays], loop,
                                 batch=False)
        self.step = params.step
        self.preview = bool(self.loop.preview)
        self.loops = [self.loop]

    faults = CornerControl.faults
    last_fault = CornerControl.last_fault
    deactivate = CornerControl.deactivate

    def update(self, k: int, values: Sequence[float]) -> tuple[float, ...]:
        """Return each actuator's force (N) for plant sample ``k`` of the model's channels."""
        return tuple(self.loop.update(k, k * self.step, values))
