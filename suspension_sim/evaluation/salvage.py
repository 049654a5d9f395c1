"""
Scoring what a damaged recording still holds, and saying exactly what it lacks.

A bag with a damaged middle, read with ``salvage`` (every intact chunk), or repaired, has
samples missing *between* samples present. Every score assumes evenly spaced samples, so
scoring across such a gap would be wrong without a word. :func:`partial_windows` therefore
refuses such a run unless salvaging, and when salvaging scores the longest stretch without
a gap inside the scoring window (the whole-run scores over the longest stretch of the
run); :func:`partial_scoring` says what the scores lack: the stretch scored, the samples
scored against those the window should hold, the missing time ranges and the damaged
chunks skipped. Samples missing only at the start or the end break no spacing; they are
scored over as before and shown in the coverage (and in ``partial``, when the window
lacks some).
"""

from __future__ import annotations

from typing import Any

from suspension_sim.evaluation.analysis import AnalysisError
from suspension_sim.evaluation.coverage import longest_stretch
from suspension_sim.evaluation.record import RunRecord


def partial_windows(run: RunRecord, window: tuple[float, float], salvage: bool
                    ) -> tuple[tuple[float, float], tuple[float, float] | None]:
    """
    Return (scoring window, whole-run window) for a run, narrowed past its gaps.

    The whole-run window is None (every sample) for a run without a gap between samples.

    Raises
    ------
    AnalysisError
        For a run with a gap between samples present, unless ``salvage``; naming the
        missing time ranges and what to do. Also when salvaging leaves no sample in the
        window.

    """
    covered = run.meta.get('coverage')
    gaps = None if covered is None else covered.describe_interior_gaps()
    if gaps is None:
        return window, None
    if not salvage:
        raise AnalysisError(
            f'{run.source}: {gaps}: the scores would run across a gap; suspension score '
            f'--salvage scores the longest intact stretch and says what it lacks')
    stretch = longest_stretch(run.t, covered.step, window)
    if stretch is None:
        raise AnalysisError(f'{run.source}: no sample left in the scoring window '
                            f'{window[0]:g}..{window[1]:g} s (missing '
                            f'{covered.interior_gap_ranges()})')
    return stretch, longest_stretch(run.t, covered.step)


def partial_scoring(run: RunRecord, window: tuple[float, float],
                    scored: tuple[float, float], whole: tuple[float, float] | None,
                    samples: int) -> dict[str, Any] | None:
    """
    Return what the scores of a run lack, or None when they lack nothing.

    ``window`` is the scoring window asked for, ``scored`` the stretch scored (s), ``whole``
    the stretch of the whole-run scores (None: every sample) and ``samples`` the samples
    scored. The dict holds ``scored`` (s, s), ``whole_run`` (s, s or None), ``samples``,
    ``expected`` (samples the window should hold), ``fraction`` (samples / expected),
    ``missing`` (the gaps, (s, s) each, that touch the window), ``damage`` (one line per
    damaged part of the bag found) and ``text`` (all of it in one line).
    """
    covered = run.meta.get('coverage')
    damage = [d.describe() for d in run.meta.get('damage') or ()]
    expected = samples if covered is None else max(covered.expected_in(window), samples)
    if samples >= expected and whole is None and not damage:
        return None
    missing = [] if covered is None else [
        (lo, hi) for lo, hi in covered.missing_ranges if hi >= window[0] and lo <= window[1]]
    fraction = samples / expected if expected else 0.0
    text = (f'PARTIAL: scored {scored[0]:.6g}..{scored[1]:.6g} s, {samples} of the '
            f'{expected} samples of the window ({100 * fraction:.1f} %)')
    if missing:
        text += '; missing ' + ', '.join(f'{lo:.6g}..{hi:.6g} s' for lo, hi in missing)
    if whole is not None:
        text += f'; whole-run scores over {whole[0]:.6g}..{whole[1]:.6g} s only'
    if damage:
        text += f'; {len(damage)} damaged part(s) of the bag found (listed)'
    return {'scored': scored, 'whole_run': whole, 'samples': samples, 'expected': expected,
            'fraction': fraction, 'missing': missing, 'damage': damage, 'text': text}
