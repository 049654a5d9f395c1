"""
Scores of recorded runs: every score per bag, gains against passive.

``suspension score BAG...`` is this module on the command line (its output is
:mod:`suspension_sim.evaluation.score_output`). Each bag is scored over its scenario's
scoring window chunk by chunk, in a memory that grows by 8 bytes a state
(:func:`~suspension_sim.evaluation.bag_stream.stream_run`); a bag that pass cannot take
is loaded whole (:func:`~suspension_sim.evaluation.analysis.load_run`) and scored by
:func:`score_run`, with the same scores. Among several bags, a run gets the performance
gains of eq. 11 against the passive run of the same scenario, road and mass schedule
(:func:`score_bags`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from suspension_sim.evaluation import bag_stream
from suspension_sim.evaluation.analysis import AnalysisError, config_note, load_run, scenario_of
from suspension_sim.evaluation.coverage import Coverage
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.salvage import partial_scoring, partial_windows
from suspension_sim.evaluation.scores import (acceleration_spectrum, full_scores,
                                              performance_gains, record_signals, sampling_rate,
                                              window_mask)
from suspension_sim.params import load_plant, PlantParams
from suspension_sim.scenario import Scenario

#: The upper end of the spectrum (Hz), as in the paper's Figs. 9-10.
FFT_MAX_HZ = 10.0


def score_run(run: RunRecord, plant: PlantParams | None = None,
              scenario: Scenario | None = None,
              window: tuple[float, float] | None = None,
              salvage: bool = False) -> dict[str, Any]:
    """
    Every score of one run, over its scenario's scoring window.

    Parameters
    ----------
    run : RunRecord
        The run (:func:`~suspension_sim.evaluation.analysis.load_run`).
    plant : PlantParams, optional
        Gives the travel limit and the static wheel load; default ``plant.yaml``.
    scenario : Scenario, optional
        Gives the scoring window; default the scenario named by the run's ``started`` event,
        loaded from the configuration.
    window : (float, float), optional
        The scoring window (s, s) instead of the scenario's (``score --window A:B``).
    salvage : bool
        Score a run with samples missing between others (a damaged middle) over the
        longest stretch without a gap inside the window (and the whole-run scores over the
        longest stretch of the run), flagged in ``partial``; otherwise such a run is
        refused (:func:`~suspension_sim.evaluation.salvage.partial_scoring`).

    Returns
    -------
    dict
        ``scores``: :func:`~suspension_sim.evaluation.scores.full_scores` (the keys of
        :data:`~suspension_sim.evaluation.scores.SCORES`, SI units); ``fft``: ``frequency``
        (Hz) and ``magnitude`` (m/s^2) arrays, the body acceleration's spectrum over 0-10 Hz
        (:func:`~suspension_sim.evaluation.scores.acceleration_spectrum` of the windowed
        samples); ``full_run``: the same scores over the whole run (so ringing after a
        short scoring window shows); ``window`` (s, s); ``scored_span`` (s, s): the first
        and last sample scored, narrower than the window when samples are missing;
        ``sampling_rate`` (Hz); ``samples`` scored; ``states`` in the bag; ``counts``:
        messages per topic; ``coverage``: the run's
        :class:`~suspension_sim.evaluation.coverage.Coverage`; ``partial``: None, or what
        the scores lack (:func:`~suspension_sim.evaluation.salvage.partial_scoring`).

    Raises
    ------
    AnalysisError
        If the scenario is unknown, the window holds no uniformly spaced samples, or
        (unless ``salvage``) samples are missing between others.

    """
    plant = plant or load_plant()
    scenario = scenario if scenario is not None else scenario_of(run)
    if window is None:
        window = (scenario.score_start, scenario.score_end)
    acc = run['body_acceleration']
    signals = (run.t, acc, run['deflection'], run['tire_load'])
    scored_window, whole = partial_windows(run, window, salvage)
    try:
        mask = window_mask(run.t, scored_window)
        scores = full_scores(*signals, scored_window, plant, **record_signals(run))
        # A window holding every sample (a random road scored over the whole run) gives
        # the whole run's scores: computed once, not twice (the weighting is two FFTs).
        full_run = (dict(scores) if mask.all()
                    else full_scores(*signals, whole, plant, **record_signals(run)))
        fs = sampling_rate(run.t[mask])
        frequency, magnitude = acceleration_spectrum(acc[mask], fs, FFT_MAX_HZ)
    except ValueError as exc:
        raise AnalysisError(f'{run.source}: cannot score over {window[0]:g}..{window[1]:g} '
                            f's: {exc}') from None
    scored = run.t[mask]
    return {'scores': scores, 'full_run': full_run,
            'fft': {'frequency': frequency, 'magnitude': magnitude},
            'window': window, 'scored_span': (float(scored[0]), float(scored[-1])),
            'sampling_rate': fs, 'samples': int(mask.sum()), 'states': int(run.t.size),
            'counts': dict(run.meta['topic_counts']), 'coverage': run.meta.get('coverage'),
            'partial': partial_scoring(run, window, scored_window, whole, int(mask.sum()))}


@dataclass
class RunScore:
    """
    The scores of one bag, and its gains against its passive partner.

    ``gains`` are eq. 11's ``1 - |obj| / |obj_passive|`` (unitless) for
    :data:`~suspension_sim.evaluation.scores.BASIC_SCORES` and ``acc_wk_rms``, against
    ``reference`` (the passive run of the same scenario, road and mass schedule among the
    bags scored together); None for a passive run and for a run without such a partner.
    ``spectrum`` is (frequencies in Hz, magnitudes in m/s^2) over 0-10 Hz; ``full_run``
    the scores over the whole run.
    """

    path: Path
    scenario: str
    controller: str | None
    mass: str
    scores: dict[str, Any]
    gains: dict[str, float] | None
    spectrum: tuple[np.ndarray, np.ndarray]
    reference: Path | None = None
    window: tuple[float, float] = (0.0, 0.0)
    sampling_rate: float = math.nan
    samples: int = 0
    states: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    finished: dict | None = None
    controller_text: str = '?'
    controller_gains: dict[str, str] = field(default_factory=dict)
    scored_span: tuple[float, float] = (0.0, 0.0)
    coverage: Coverage | None = None
    full_run: dict[str, Any] = field(default_factory=dict)
    partial: dict[str, Any] | None = None
    config_note: str | None = None


def _is_passive(run: RunRecord) -> bool:
    return run.meta['law'] == 'passive' and not run.meta['switches']


def _same_road_and_mass(run: RunRecord, other: RunRecord, window: tuple[float, float]) -> bool:
    """
    Whether both runs saw the same road and sprung mass in the scoring window.

    The same road heights and sprung masses at the same stamps: compared sample by sample
    when both records hold their samples, else through digests of them over the window
    (:func:`~suspension_sim.evaluation.bag_stream.window_digest`).
    """
    if not (run.meta.get('streamed') or other.meta.get('streamed')):
        mine, theirs = window_mask(run.t, window), window_mask(other.t, window)
        if not np.array_equal(run.meta['t_ns'][mine], other.meta['t_ns'][theirs]):
            return False
        return all(np.array_equal(run[name][mine], other[name][theirs])
                   for name in ('road_height', 'sprung_mass'))
    mine, theirs = _digest(run, window), _digest(other, window)
    return mine is not None and mine == theirs


def _digest(run: RunRecord, window: tuple[float, float]) -> tuple | None:
    """Return the digests of a run's stamps, road heights and sprung masses in ``window``."""
    kept = run.meta.get('window_digest')
    if kept is not None and kept[0] == window:
        return kept[1]
    if not run.meta.get('streamed'):
        digest = bag_stream.Digest(window)
        digest.add(run.meta['t_ns'], run.t, run.channels)
        return digest.value()
    return bag_stream.window_digest(run.meta['path'], window)


def _run_score(run: RunRecord, scenario: Scenario, scored: dict, gains: dict | None,
               reference: Path | None) -> RunScore:
    return RunScore(
        run.meta['path'], scenario.name, run.meta['law'], run.mass, scored['scores'], gains,
        (scored['fft']['frequency'], scored['fft']['magnitude']), reference,
        scored['window'], scored['sampling_rate'], scored['samples'], scored['states'],
        scored['counts'], run.meta['finished'], run.controller, run.meta['controller_gains'],
        scored['scored_span'], scored['coverage'], scored['full_run'], scored['partial'],
        config_note(run))


def score_bags(paths: Iterable[str | os.PathLike], plant: PlantParams | None = None,
               *, indexed: bool = True,
               failures: list[tuple[str, str]] | None = None,
               window: tuple[float, float] | None = None,
               salvage: bool = False) -> list[RunScore]:
    """
    Score every bag of ``paths``, with gains against a passive partner among them.

    A run's partner is a passive run (``controller_active`` says ``passive``, no switch)
    of the same scenario whose road height and sprung mass equal the run's, sample for
    sample, over the scoring window: the same road and the same mass schedule. The
    gains are :func:`~suspension_sim.evaluation.scores.performance_gains` of the two score
    sets. ``window`` (s, s), when given, replaces every scenario's scoring window. A bag's
    scenario and plant are those it carries; an older bag's are the configuration folder's
    (its :attr:`RunScore.config_note` says so). ``plant``, when given, replaces both.
    ``salvage`` reads the intact chunks of damaged bags and scores runs with a gap over
    their longest intact stretch, flagged in ``RunScore.partial`` (see :func:`score_run`).

    ``failures``, if given, collects ``(path, one-line reason)`` of each bag that cannot
    be read or scored, and the others are scored; otherwise the first such bag raises.

    Raises
    ------
    AnalysisError
        On the first bag that cannot be read or scored (one line naming it), unless
        ``failures`` collects them.

    """
    runs: list[tuple[RunRecord, Scenario, dict]] = []
    scenarios: dict[str, Scenario] = {}
    folder_plant: list[PlantParams] = []

    def resolve(run: RunRecord) -> tuple[Scenario, PlantParams]:
        config = run.meta['run_config']
        if config is not None:
            # The bag's own scenario and plant: it scores as it ran, wherever it is.
            return config.scenario, plant or config.plant
        if run.scenario not in scenarios:
            scenarios[run.scenario] = scenario_of(run)
        if not folder_plant:
            folder_plant.append(plant or load_plant())
        return scenarios[run.scenario], folder_plant[0]

    for path in paths:
        try:
            streamed = None
            if indexed and not salvage:
                try:
                    streamed = bag_stream.stream_run(path, resolve, window)
                except bag_stream.NotStreamable:
                    pass        # read whole, as before: it says what is wrong with the bag
            if streamed is not None:
                run, scored = streamed
                scenario = resolve(run)[0]
                scored['partial'] = partial_scoring(run, scored['window'], scored['window'],
                                                    None, scored['samples'])
            else:
                run = load_run(path, indexed=indexed, salvage=salvage)
                scenario, run_plant = resolve(run)
                scored = score_run(run, run_plant, scenario, window, salvage)
            runs.append((run, scenario, scored))
        except AnalysisError as exc:
            if failures is None:
                raise
            failures.append((str(path), str(exc)))
    results = []
    for run, scenario, scored in runs:
        gains = reference = None
        if not _is_passive(run):
            for other, _, other_scored in runs:
                if (_is_passive(other) and other.scenario == run.scenario
                        and _same_road_and_mass(run, other, scored['window'])):
                    gains = performance_gains(scored['scores'], other_scored['scores'])
                    reference = other.meta['path']
                    break
        results.append(_run_score(run, scenario, scored, gains, reference))
    return results
