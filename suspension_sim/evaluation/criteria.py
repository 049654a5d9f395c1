"""
The testbed's verdict: its plant, its whole-run scores and its limits (plain numpy).

The paper judges a run on a scoring window with eqs. 9-10. The testbed judges every run on
the whole run, on a physically valid plant (``config/criteria.yaml``: tire lift-off and
bump stops on), with the limits of the active-suspension literature:

- comfort: the ISO 2631-1 Wk-weighted rms body acceleration ``a_w`` (m/s^2), the unweighted
  rms beside it;
- road holding: ``rms(F_dyn) / F_static <= fdyn_rms_ratio_max`` (a third) with
  ``F_static = (m_c + m_w) g``, and the tire off the road in at most
  ``airborne_percent_max`` of the samples (the 3-sigma tail of that third; the tuner asks
  for none at all);
- travel: ``max|x_c - x_w| / travel_limit <= travel_ratio_max`` on discrete events (bump,
  sine) and ``travel_sigma rms(x_c - x_w) / travel_limit`` on random roads;
- actuator: saturated in at most ``saturated_fraction_max`` of the samples.

Every limit is also a normalised constraint ``g`` (feasible when ``g <= 0``):
``g = measure / limit - 1`` for the ratios, the lift-off percentage and the saturated
fraction; a zero limit (the tuner's lift-off: none at all) takes the percentage itself.
The total violation ``sum_i max(0, g_i)`` ranks infeasible candidates in the tuner.

:func:`whole_run_scores` takes signals along their last axis, so one run (1-D) and a batch
(2-D, one row per member) are scored by the same code, with the statistics every score
uses (:class:`~suspension_sim.evaluation.streaming.Running`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from suspension_msgs_py.config import config_dir, load_yaml
from suspension_sim.evaluation.scores import limit_counts
from suspension_sim.evaluation.streaming import Running
from suspension_sim.evaluation.weighting import wk_rms
from suspension_sim.params import PlantParams

#: Road kinds whose travel is judged on ``travel_sigma`` times its rms (a random road has
#: no largest event; its peak grows with the length of the run).
RANDOM_ROADS = ('iso8608',)

#: The constraints of :func:`constraints`, in report order.
CONSTRAINTS = ('road_holding', 'lift_off', 'travel', 'actuator')

#: The whole-run scores (:func:`whole_run_scores`): name -> (unit, meaning).
WHOLE_RUN_SCORES = {
    'acc_wk_rms': ('m/s^2', 'ISO 2631-1 Wk-weighted rms body acceleration, whole run'),
    'acc_rms': ('m/s^2', 'rms body acceleration, whole run'),
    'fdyn_rms_ratio': ('-', 'rms F_dyn / static load (m_c + m_w) g'),
    'fdyn_peak_ratio': ('-', 'max |F_dyn| / static load'),
    'fdyn_lift_ratio': ('-', 'max F_dyn / static load: how near the tire came to lifting off '
                             '(1: it did)'),
    'travel_peak_ratio': ('-', 'max |x_c - x_w| / travel limit'),
    'travel_sigma_ratio': ('-', 'travel_sigma rms(x_c - x_w) / travel limit'),
    'airborne_samples': ('-', 'samples with the tire off the road'),
    'airborne_percent': ('%', 'percentage of samples with the tire off the road'),
    'stop_contacts': ('-', 'times the travel went beyond the limit'),
    'saturated_fraction': ('-', 'fraction of samples with the force at its limit'),
    'samples': ('-', 'samples scored'),
}


@dataclass(frozen=True)
class Criteria:
    """The validated content of ``criteria.yaml`` (see the file for each field)."""

    tire_liftoff: bool = True
    bump_stop: bool = True
    fdyn_rms_ratio_max: float = 1.0 / 3.0
    airborne_percent_max: float = 0.0
    travel_ratio_max: float = 1.0
    travel_sigma: float = 3.0
    saturated_fraction_max: float = 0.01
    tuning_airborne_percent_max: float = 0.0
    source: str = ''

    def plant(self, plant: PlantParams) -> PlantParams:
        """Return ``plant`` with the testbed's lift-off and bump-stop options."""
        return replace(plant, tire_liftoff=self.tire_liftoff, bump_stop=self.bump_stop)


def load_criteria(path: str | os.PathLike | None = None) -> Criteria:
    """Load ``criteria.yaml`` (default: the one in :func:`config_dir`), refusing bad values."""
    fields = load_yaml(Path(path) if path is not None else config_dir() / 'criteria.yaml')
    plant = fields.section('plant')
    limits = fields.section('limits')
    tuning = fields.section('tuning')
    criteria = Criteria(
        tire_liftoff=plant.boolean('tire_liftoff'), bump_stop=plant.boolean('bump_stop'),
        fdyn_rms_ratio_max=limits.number('fdyn_rms_ratio_max', positive=True, maximum=10.0),
        airborne_percent_max=limits.number('airborne_percent_max', nonnegative=True,
                                           maximum=100.0),
        travel_ratio_max=limits.number('travel_ratio_max', positive=True, maximum=10.0),
        travel_sigma=limits.number('travel_sigma', positive=True, maximum=10.0),
        saturated_fraction_max=limits.number('saturated_fraction_max', nonnegative=True,
                                             maximum=1.0),
        tuning_airborne_percent_max=tuning.number('airborne_percent_max', nonnegative=True,
                                                  maximum=100.0),
        source=fields.source)
    for section in (plant, limits, tuning, fields):
        section.reject_unknown()
    return criteria


def whole_run_scores(body_acceleration, deflection, tire_load, *, fs: float,
                     static_load, travel_limit: float, saturated_samples=None,
                     travel_sigma: float = 3.0) -> dict[str, Any]:
    """
    Score whole runs for the testbed's verdict, one run per row of the signals.

    Parameters
    ----------
    body_acceleration, deflection, tire_load : array_like
        x_c'' (m/s^2), x_c - x_w (m) and F_dyn (N), equally spaced along the last axis: one
        run (1-D) or a batch (2-D, one run per row).
    fs : float
        Sampling rate in Hz.
    static_load : float or array_like
        ``(m_c + m_w) g`` in N: one per run, or one per sample (the shape of the signals)
        where the sprung mass changes during the run.
    travel_limit : float
        The allowed travel in m.
    saturated_samples : int or array_like, optional
        Samples with the force at the actuator limit, per run; NaN fraction without it.
    travel_sigma : float
        The multiple of the rms travel of ``travel_sigma_ratio``.

    Returns
    -------
    dict
        The keys of :data:`WHOLE_RUN_SCORES`: floats for one run, ``(N,)`` arrays for a
        batch.

    """
    acc, defl, fdyn = (np.asarray(x, dtype=float)
                       for x in (body_acceleration, deflection, tire_load))
    if acc.shape != defl.shape or acc.shape != fdyn.shape or acc.shape[-1] < 2:
        raise ValueError('the signals must have the same shape, with at least 2 samples')
    samples = acc.shape[-1]
    static = np.asarray(static_load, dtype=float)
    per_sample = static if static.shape == acc.shape else static[..., None]
    # The ratios use the lowest static load of the run (the strictest, for a mass that
    # changes); lift-off is counted against each sample's own load.
    static = per_sample.min(axis=-1)
    # limit_counts takes (m_c + m_w) g as its parts: the whole load and g = 1 give it.
    counts = limit_counts(defl, fdyn, per_sample, 0.0, 1.0, travel_limit)
    airborne = np.asarray(counts['airborne_samples'])
    saturated = (np.full(acc.shape[:-1], np.nan) if saturated_samples is None
                 else np.asarray(saturated_samples, dtype=float))
    body = Running(('rms',), acc.shape[:-1]).add(acc)
    travel = Running(('peak', 'rms'), acc.shape[:-1]).add(defl)
    load = Running(('peak', 'max', 'rms'), acc.shape[:-1]).add(fdyn)
    scores = {
        'acc_wk_rms': wk_rms(acc, fs),
        'acc_rms': body.rms(),
        'fdyn_rms_ratio': load.rms() / static,
        'fdyn_peak_ratio': load.peak() / static,
        'fdyn_lift_ratio': load.maximum() / static,
        'travel_peak_ratio': travel.peak() / travel_limit,
        'travel_sigma_ratio': travel_sigma * travel.rms() / travel_limit,
        'airborne_samples': airborne,
        'airborne_percent': 100.0 * airborne / samples,
        'stop_contacts': np.asarray(counts['stop_contacts']),
        'saturated_fraction': saturated / samples,
        'samples': np.full(acc.shape[:-1], samples),
    }
    if acc.ndim == 1:
        return {name: (int(v) if name in ('airborne_samples', 'stop_contacts', 'samples')
                       else float(v)) for name, v in scores.items()}
    return scores


def is_random(road_kind: str) -> bool:
    """Return True for a road judged by its rms travel (:data:`RANDOM_ROADS`)."""
    return road_kind in RANDOM_ROADS


def constraints(scores: Mapping[str, Any], random_road, criteria: Criteria,
                margin: float = 0.0, tuning: bool = False) -> dict[str, np.ndarray]:
    """
    Return the normalised constraints ``g`` of whole-run scores (feasible where ``g <= 0``).

    Parameters
    ----------
    scores : mapping
        :func:`whole_run_scores` of one run or a batch.
    random_road : bool or array_like of bool
        Per run: judge the travel on its rms (random road) rather than its peak.
    criteria : Criteria
        The limits.
    margin : float
        A fraction (0 <= margin < 1) taken off every limit: the tuner keeps a margin so
        that a candidate at the edge on its tuning roads still holds on other roads.
    tuning : bool
        Judge lift-off by the tuner's own limit (``tuning.airborne_percent_max``).

    Returns
    -------
    dict
        ``road_holding``, ``lift_off`` (percentage points), ``travel`` and ``actuator``,
        each a float or an ``(N,)`` array (NaN scores give NaN: see :func:`violation`).

    """
    keep = 1.0 - margin
    travel = np.where(random_road, scores['travel_sigma_ratio'], scores['travel_peak_ratio'])
    saturated = np.asarray(scores['saturated_fraction'], dtype=float)
    out = {
        'road_holding': np.asarray(scores['fdyn_rms_ratio'])
        / (keep * criteria.fdyn_rms_ratio_max) - 1.0,
        'lift_off': _lift_off(np.asarray(scores['airborne_percent']), keep,
                              criteria.tuning_airborne_percent_max if tuning
                              else criteria.airborne_percent_max),
        'travel': travel / (keep * criteria.travel_ratio_max) - 1.0,
        'actuator': (saturated / (keep * criteria.saturated_fraction_max) - 1.0
                     if criteria.saturated_fraction_max > 0 else 100.0 * saturated),
    }
    return {name: out[name] for name in CONSTRAINTS}


def _lift_off(percent: np.ndarray, keep: float, limit: float) -> np.ndarray:
    """Return the lift-off constraint: normalised by its limit, or in points for a zero one."""
    return percent / (keep * limit) - 1.0 if limit > 0 else percent


def violation(g: Mapping[str, Any]) -> np.ndarray:
    """Return the total violation ``sum max(0, g)``; a NaN constraint counts as infinite."""
    total = sum(np.maximum(np.nan_to_num(np.asarray(v, dtype=float), nan=np.inf), 0.0)
                for v in g.values())
    return np.asarray(total)


def broken(g: Mapping[str, Any]) -> list[str]:
    """Return the names of the constraints one run breaks (``g > 0`` or NaN)."""
    return [name for name, v in g.items() if not float(v) <= 0.0]


def describe_broken(scores: Mapping[str, Any], g: Mapping[str, Any], random_road: bool,
                    criteria: Criteria) -> str:
    """One line naming every limit one run breaks, with its measure and the limit."""
    text = {
        'road_holding': f"rms F_dyn / F_static {scores['fdyn_rms_ratio']:.3g} > "
                        f'{criteria.fdyn_rms_ratio_max:.3g}',
        'lift_off': f"tire off the road in {scores['airborne_percent']:.3g} % of samples > "
                    f'{criteria.airborne_percent_max:g} %',
        'travel': (f'{criteria.travel_sigma:g} sigma travel / limit '
                   f"{scores['travel_sigma_ratio']:.3g}" if random_road else
                   f"peak travel / limit {scores['travel_peak_ratio']:.3g}")
        + f' > {criteria.travel_ratio_max:g}',
        'actuator': f"saturated in {100 * scores['saturated_fraction']:.3g} % of samples > "
                    f'{100 * criteria.saturated_fraction_max:g} %',
    }
    return '; '.join(text[name] for name in broken(g))


#: The signals a batch records for :func:`batch_scores`.
RECORDED = ('body_acceleration', 'deflection', 'tire_load')


def batch_scores(result, step: float, static_load, travel_limit: float,
                 criteria: Criteria) -> dict[str, np.ndarray]:
    """
    :func:`whole_run_scores` of every member of a batch run with ``record=RECORDED``.

    Members that ran for fewer steps than others are scored over their own run only (the
    batch pads them with NaN). ``static_load`` is one value (N) per member.
    """
    signals = result.signals
    count = len(result.steps)
    static = np.broadcast_to(np.asarray(static_load, dtype=float), (count,))
    out: dict[str, np.ndarray] = {}
    for last in np.unique(result.steps):
        rows = np.flatnonzero(result.steps == last)
        part = whole_run_scores(
            *(np.atleast_2d(signals[name][rows, :last + 1]) for name in RECORDED),
            fs=1.0 / step, static_load=static[rows], travel_limit=travel_limit,
            saturated_samples=result.saturated_steps[rows],
            travel_sigma=criteria.travel_sigma)
        for name, values in part.items():
            column = out.setdefault(name, np.full(count, np.nan))
            column[rows] = values
    return out


def run_scores(result, plant: PlantParams, criteria: Criteria) -> dict[str, Any]:
    """Return :func:`whole_run_scores` of one ``simulate.run`` result on ``plant``."""
    static = (np.asarray(result['sprung_mass'], dtype=float) + plant.unsprung_mass) \
        * plant.gravity
    return whole_run_scores(result['body_acceleration'], result['deflection'],
                            result['tire_load'], fs=1.0 / plant.step, static_load=static,
                            travel_limit=plant.travel_limit,
                            saturated_samples=result.counts['saturated_steps'],
                            travel_sigma=criteria.travel_sigma)


def validity_flags(record, plant: PlantParams) -> dict[str, Any]:
    """
    Return where a run left the model's validity, over the whole run.

    ``airborne_samples`` (the tire off the road, or with the linear tire, pulling the wheel
    down), ``stop_contacts`` (the travel beyond the limit, where a real car hits its stop)
    and ``fdyn_peak_ratio`` (max |F_dyn| over the static load), of a
    :class:`~suspension_sim.evaluation.record.RunRecord` run on ``plant``.
    """
    mass = np.asarray(record['sprung_mass'], dtype=float)
    counts = limit_counts(record['deflection'], record['tire_load'], mass, plant.unsprung_mass,
                          plant.gravity, plant.travel_limit)
    static = float(np.min((mass + plant.unsprung_mass) * plant.gravity))
    peak = float(Running(('peak',)).add(record['tire_load']).peak())
    return {**counts, 'samples': int(mass.size), 'fdyn_peak_ratio': peak / static}


def whole_run_verdict(result, plant: PlantParams, criteria: Criteria,
                      random_road: bool) -> dict[str, Any]:
    """
    Return the whole-run scores of one run on ``plant`` and the testbed limits it breaks.

    ``result`` is a ``simulate.run`` result or a graph's record (the channels of
    :func:`run_scores`, ``counts['saturated_steps']``); ``random_road`` judges the travel
    on its rms. The keys of :func:`whole_run_scores`, ``constraints`` (name -> g) and
    ``limits_broken`` (names, see :func:`broken`).
    """
    scores = run_scores(result, plant, criteria)
    limits = constraints(scores, random_road, criteria)
    return {**scores, 'constraints': {k: float(v) for k, v in limits.items()},
            'limits_broken': broken(limits)}


def format_whole_run(whole: Mapping[str, Any], plant_label: str) -> str:
    """One line of a :func:`whole_run_verdict`: its scores and the testbed limits' verdict."""
    return (f"whole run ({plant_label} plant): Wk rms {whole['acc_wk_rms']:.4f} m/s^2, "
            f"rms {whole['acc_rms']:.4f} m/s^2, rms F_dyn / F_static "
            f"{whole['fdyn_rms_ratio']:.3f}, tire off the road in "
            f"{whole['airborne_samples']} samples, {whole['stop_contacts']} stop contacts, "
            f"saturated {100 * whole['saturated_fraction']:.2f} %; testbed limits: "
            + (', '.join(whole['limits_broken']) + ' broken' if whole['limits_broken']
               else 'kept'))
