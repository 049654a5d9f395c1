"""Scores of a run (SPEC section 4, paper section 2.2): plain numpy on sampled signals."""

from __future__ import annotations

import numpy as np

#: Score name -> (unit, description), in report order.
SCORES = {
    'acc_max': ('m/s^2', 'maximum body acceleration'),
    'acc_min': ('m/s^2', 'minimum body acceleration'),
    'acc_rms': ('m/s^2', 'rms body acceleration'),
    'defl_max': ('m', 'maximum |suspension deflection|'),
    'defl_std': ('m', 'standard deviation of suspension deflection'),
    'fdyn_max': ('N', 'maximum |dynamic tire load|'),
    'fdyn_rms': ('N', 'rms dynamic tire load'),
}


def rms(x) -> float:
    """Root mean square of a sampled signal."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x)))


def basic_scores(body_acceleration, deflection, tire_load) -> dict[str, float]:
    """The time-domain scores of :data:`SCORES` from equally sampled signals (SI units)."""
    acc = np.asarray(body_acceleration, dtype=float)
    defl = np.asarray(deflection, dtype=float)
    fdyn = np.asarray(tire_load, dtype=float)
    if acc.size == 0:
        raise ValueError('no samples in the scoring window')
    return {
        'acc_max': float(np.max(acc)),
        'acc_min': float(np.min(acc)),
        'acc_rms': rms(acc),
        'defl_max': float(np.max(np.abs(defl))),
        'defl_std': float(np.std(defl)),
        'fdyn_max': float(np.max(np.abs(fdyn))),
        'fdyn_rms': rms(fdyn),
    }


def score_result(result) -> dict[str, float]:
    """Scores of a :class:`~suspension_sim.simulate.SimResult` over its scoring window."""
    mask = result.window()
    return basic_scores(result.signals['body_acceleration'][mask],
                        result.signals['deflection'][mask],
                        result.signals['tire_load'][mask])
