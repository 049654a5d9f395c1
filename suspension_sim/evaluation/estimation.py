"""
How far the loop's body position and velocity estimates are from the truth in a run.

``simulate`` records the complementary filter's estimates (``estimated_position``,
``estimated_velocity``) beside the plant's true ``body_position`` and ``body_velocity``;
:func:`estimation_errors` compares them over the scoring window. The table of the
estimator's error on each road in docs/sensors.md is :func:`road_errors` (checked by
``tests/test_estimation.py``).
"""

from __future__ import annotations

import numpy as np
from suspension_control.estimators import loop_settings
from suspension_sim.evaluation.scores import rms
from suspension_sim.evaluation.simulate import run

#: The paper's roads docs/sensors.md tabulates.
ROADS = ('bump', 'bump_plus25', 'sine', 'random_d')


def estimation_errors(record) -> dict[str, float]:
    """
    Return the rms estimate errors and the rms true signals over the scoring window.

    Keys ``position_error`` and ``position_rms`` (m), ``velocity_error`` and
    ``velocity_rms`` (m/s).
    """
    mask = record.window_mask()
    out = {}
    for name, truth in (('position', 'body_position'), ('velocity', 'body_velocity')):
        true = np.asarray(record[truth])[mask]
        out[f'{name}_error'] = rms(np.asarray(record[f'estimated_{name}'])[mask] - true)
        out[f'{name}_rms'] = rms(true)
    return out


def road_errors(controller: str = 'tdc', sensors: str = 'realistic',
                roads=ROADS) -> dict[str, dict[str, float]]:
    """Return :func:`estimation_errors` of ``controller`` reading its estimates, per road."""
    loop = loop_settings(measurement={controller: 'estimated'})
    return {road: estimation_errors(run(road, controller, sensors=sensors, loop=loop))
            for road in roads}
