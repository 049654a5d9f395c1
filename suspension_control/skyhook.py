"""Skyhook damping (beyond the paper): a damper between the body and an inertial "sky"."""

from __future__ import annotations

import math

from suspension_control.base import Controller, GainSpec
from suspension_control.measurement import Measurement


class SkyhookController(Controller):
    """
    ``F = -c_sky x_c'``: damps the absolute body velocity.

    Reads the sensor ``body_velocity`` (x_c', m/s). Stateless; on activation the base class
    fades the difference to the previous force out over ``TRANSFER_TIME``.

    Gains
    -----
    c_sky : float
        Skyhook damping (N s/m), default 2000 (assumed, docs/model.md).
    """

    NAME = 'skyhook'
    GAINS = (
        GainSpec('c_sky', 'float', 'skyhook damping coefficient, N s/m', minimum=0.0,
                 maximum=1.0e6),
    )

    def _configure(self) -> None:
        self._c_sky = self.gains['c_sky']
        self._force = 0.0

    def _reset(self, previous_force: float) -> None:
        self._force = 0.0

    def _compute(self, t: float, dt: float, m: Measurement) -> float:
        force = -self._c_sky * m.body_velocity
        if math.isfinite(force):  # else the base class reports the fault
            self._force = force
        return force

    def _diagnostics(self) -> dict[str, float]:
        return {'law_force': self._force}
