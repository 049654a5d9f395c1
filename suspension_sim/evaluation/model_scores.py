"""
Scores of any vehicle model's run, per channel by the functions of :mod:`.scores`.

- Comfort, per channel of ``COMFORT_CHANNELS`` (the half car's heave and pitch
  accelerations): the rms (:func:`~suspension_sim.evaluation.scores.rms`) and the ISO
  2631-1 Wk-weighted rms (:func:`~suspension_sim.evaluation.weighting.wk_rms`). ISO 2631-1
  weights a rotation with We, not Wk; the pitch's Wk value is a comparison between laws on
  one weighting, not a standard's comfort figure.
- Per corner: travel (the deflection's rms and peak, and the margin to the corner's travel
  limit); dynamic tire load (rms and peak, by
  :func:`~suspension_sim.evaluation.scores.basic_scores`, and each relative to the tire's
  static load of ``static_tire_loads`` at the run's mass); the actuator's effort
  (:func:`~suspension_sim.evaluation.scores.actuator_scores`: rms and peak force, rms
  power, energy, samples at the limit).
"""

from __future__ import annotations

import numpy as np
from suspension_sim.evaluation.scores import actuator_scores, basic_scores, rms, sampling_rate
from suspension_sim.evaluation.weighting import wk_rms
from suspension_sim.models.base import VehicleModel

#: Per corner: score suffix -> (unit, description).
CORNER_SCORES = {
    'travel_rms': ('m', 'rms suspension deflection'),
    'travel_max': ('m', 'maximum |suspension deflection|'),
    'travel_margin': ('m', 'travel limit - maximum |deflection|'),
    'fdyn_rms': ('N', 'rms dynamic tire load'),
    'fdyn_max': ('N', 'maximum |dynamic tire load|'),
    'fdyn_rms_ratio': ('-', 'rms dynamic tire load / lowest static tire load'),
    'fdyn_max_ratio': ('-', 'maximum |dynamic tire load| / static tire load'),
    'force_rms': ('N', 'rms actuator force (after saturation)'),
    'force_max': ('N', 'maximum |actuator force|'),
    'power_rms': ('W', "rms actuator power |F d'|"),
    'energy': ('J', "actuator energy, sum of |F d'| dt"),
    'saturated_steps': ('-', 'samples with the force at the actuator limit'),
}


def comfort_unit(channel: str) -> str:
    """Return the unit of a comfort channel: rad/s^2 for a rotation (pitch, roll)."""
    return 'rad/s^2' if channel.startswith(('pitch', 'roll')) else 'm/s^2'


def score_units(model: type[VehicleModel], params) -> dict[str, tuple[str, str]]:
    """Return every score name of :func:`model_scores` -> (unit, description), in order."""
    units = {}
    for channel in model.COMFORT_CHANNELS:
        label = channel.replace('_', ' ')
        units[f'{channel}_rms'] = (comfort_unit(channel), f'rms {label}')
        units[f'{channel}_wk_rms'] = (comfort_unit(channel), f'ISO 2631-1 Wk-weighted rms {label}')
    for corner in model.corners(params):
        for suffix, (unit, description) in CORNER_SCORES.items():
            units[f'{corner.name}_{suffix}'] = (unit, f'{corner.name}: {description}')
    return units


def model_scores(record, model: type[VehicleModel], params) -> dict[str, float]:
    """
    Score a model's :class:`~suspension_sim.evaluation.record.RunRecord` over its window.

    Parameters
    ----------
    record : RunRecord
        A run of ``model`` (:func:`~suspension_sim.evaluation.model_run.run_model`).
    model : VehicleModel subclass
        Its model.
    params
        Its parameters (one member's): the travel and force limits, and the static tire
        loads at the record's ``sprung_mass``.

    Returns
    -------
    dict of str to float
        The keys of :func:`score_units`, SI units.

    """
    mask = record.window_mask()
    if not mask.any():
        raise ValueError(f'{record.name}: no samples in the scoring window')
    fs = sampling_rate(record.t[mask])
    scores: dict[str, float] = {}
    for channel in model.COMFORT_CHANNELS:
        signal = record[channel][mask]
        scores[f'{channel}_rms'] = rms(signal)
        scores[f'{channel}_wk_rms'] = float(wk_rms(signal, fs))
    statics = model.static_tire_loads(params, record['sprung_mass'][mask])
    for corner, static in zip(model.corners(params), statics):
        p, limits = corner.prefix, corner.suspension
        deflection = record[p + 'deflection'][mask]
        load = record[p + 'tire_load'][mask]
        basic = basic_scores(record[p + 'body_acceleration'][mask], deflection, load)
        effort = actuator_scores(record[p + 'applied_force'][mask],
                                 record[p + 'body_velocity'][mask]
                                 - record[p + 'wheel_velocity'][mask],
                                 1.0 / fs, limits.actuator_force_limit)
        static = np.broadcast_to(np.asarray(static, dtype=float), load.shape)
        values = {
            'travel_rms': rms(deflection), 'travel_max': basic['defl_max'],
            'travel_margin': float(limits.travel_limit) - basic['defl_max'],
            'fdyn_rms': basic['fdyn_rms'], 'fdyn_max': basic['fdyn_max'],
            'fdyn_rms_ratio': basic['fdyn_rms'] / float(np.min(static)),
            'fdyn_max_ratio': float(np.max(np.abs(load) / static)), **effort}
        scores.update({f'{corner.name}_{name}': float(values[name]) for name in CORNER_SCORES})
    return scores
