"""
Scores of a run (SPEC section 4, paper section 2.2): plain numpy on sampled signals.

- :func:`basic_scores`: the paper's seven time-domain objectives (max, min and rms body
  acceleration; max |deflection| and its standard deviation; max |F_dyn| and rms F_dyn).
- :func:`constraint_checks`: the safety bound on the dynamic tire load (eq. 9) and the travel
  limit (eq. 10), with their margins.
- :func:`performance_gains`: ``P_g = 1 - |obj_cont| / |obj_ref|`` (eq. 11).
- :func:`acceleration_spectrum`: FFT magnitude of the body acceleration over 0-10 Hz
  (paper Figs. 9-10).
- :func:`~suspension_sim.evaluation.weighting.wk_rms`: ISO 2631-1 Wk-weighted rms acceleration
  (beyond the paper).
- :func:`full_scores`: all of the scalar ones over a scoring window.
"""

from __future__ import annotations

import math

import numpy as np
from suspension_sim.evaluation.weighting import wk_rms

#: The names :func:`basic_scores` returns, in report order.
BASIC_SCORES = ('acc_max', 'acc_min', 'acc_rms', 'defl_max', 'defl_std', 'fdyn_max',
                'fdyn_rms')

#: Score name -> (unit, description), in report order: the basic scores, then those
#: :func:`full_scores` adds. The ``*_ok`` checks are booleans (unit ``'-'``).
SCORES = {
    'acc_max': ('m/s^2', 'maximum body acceleration'),
    'acc_min': ('m/s^2', 'minimum body acceleration'),
    'acc_rms': ('m/s^2', 'rms body acceleration'),
    'defl_max': ('m', 'maximum |suspension deflection|'),
    'defl_std': ('m', 'standard deviation of suspension deflection'),
    'fdyn_max': ('N', 'maximum |dynamic tire load|'),
    'fdyn_rms': ('N', 'rms dynamic tire load'),
    'acc_wk_rms': ('m/s^2', 'ISO 2631-1 Wk-weighted rms body acceleration'),
    'travel_ok': ('-', 'max |deflection| <= travel limit (eq. 10)'),
    'travel_limit': ('m', 'allowed suspension travel'),
    'travel_margin': ('m', 'travel limit - max |deflection|'),
    'tire_load_ok': ('-', 'rms F_dyn < static wheel load (eq. 9)'),
    'tire_load_peak_ok': ('-', 'max |F_dyn| < static wheel load'),
    'static_wheel_load': ('N', '(m_c + m_w) g at nominal mass, the bound of eq. 9'),
    'tire_load_margin': ('N', 'static wheel load - rms F_dyn'),
    'tire_load_peak_margin': ('N', 'static wheel load - max |F_dyn|'),
}

#: Objectives :func:`performance_gains` compares when both runs have them (besides the basic
#: scores, which are required).
EXTRA_OBJECTIVES = ('acc_wk_rms',)

#: Tolerance (s) of the scoring-window test, as in ``SimResult.window``.
WINDOW_TOLERANCE = 1e-9

#: Largest deviation of a sample spacing from the mean spacing accepted as uniform: this
#: fraction of the spacing plus :data:`SPACING_ATOL` (s, for nanosecond time stamps).
SPACING_RTOL = 1e-6
SPACING_ATOL = 2e-9


def rms(x) -> float:
    """Root mean square of a sampled signal (same unit as ``x``)."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x)))


def basic_scores(body_acceleration, deflection, tire_load) -> dict[str, float]:
    """
    Return the seven time-domain scores of :data:`BASIC_SCORES` from equally sampled signals.

    Parameters
    ----------
    body_acceleration : array_like
        Body acceleration x_c'' in m/s^2.
    deflection : array_like
        Suspension deflection x_c - x_w in m.
    tire_load : array_like
        Dynamic tire load F_dyn in N.

    Returns
    -------
    dict of str to float
        Exactly the keys of :data:`BASIC_SCORES`, in SI units (see :data:`SCORES`).

    """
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


def score_result(record) -> dict[str, float]:
    """Return the basic scores of a :class:`~suspension_sim.evaluation.record.RunRecord` over its window."""
    mask = record.window_mask()
    return basic_scores(record['body_acceleration'][mask], record['deflection'][mask],
                        record['tire_load'][mask])


def constraint_checks(deflection, tire_load, sprung_mass: float, unsprung_mass: float,
                      gravity: float, travel_limit: float) -> dict[str, float | bool]:
    """
    Return the paper's constraints (eqs. 9 and 10) on a run, with their values and margins.

    Parameters
    ----------
    deflection : array_like
        Suspension deflection x_c - x_w in m.
    tire_load : array_like
        Dynamic tire load F_dyn in N.
    sprung_mass, unsprung_mass : float
        m_c and m_w in kg; the bound of eq. 9 is the static wheel load ``(m_c + m_w) g``.
    gravity : float
        g in m/s^2.
    travel_limit : float
        Allowed suspension travel Delta x_c-w,max in m.

    Returns
    -------
    dict
        ``travel_ok`` (bool): ``max |x_c - x_w| <= travel_limit`` (eq. 10, on the magnitude);
        ``tire_load_ok`` (bool): ``rms F_dyn < (m_c + m_w) g`` (eq. 9, on the rms as the
        paper states it); ``tire_load_peak_ok`` (bool): the same on ``max |F_dyn|``, the
        stricter check that the tire never leaves the road; the values ``defl_max`` (m),
        ``fdyn_rms`` and ``fdyn_max`` (N) under their :data:`SCORES` names; the limits
        ``travel_limit`` (m) and ``static_wheel_load`` (N); and the margins limit - value
        ``travel_margin`` (m), ``tire_load_margin`` and ``tire_load_peak_margin`` (N),
        negative when violated. A NaN in a signal fails its checks.

    """
    defl = np.asarray(deflection, dtype=float)
    fdyn = np.asarray(tire_load, dtype=float)
    if defl.size == 0 or fdyn.size == 0:
        raise ValueError('no samples to check the constraints on')
    defl_max = float(np.max(np.abs(defl)))
    fdyn_rms = rms(fdyn)
    fdyn_max = float(np.max(np.abs(fdyn)))
    travel_limit = float(travel_limit)
    static = float((sprung_mass + unsprung_mass) * gravity)
    return {
        'travel_ok': bool(defl_max <= travel_limit),
        'defl_max': defl_max,
        'travel_limit': travel_limit,
        'travel_margin': travel_limit - defl_max,
        'tire_load_ok': bool(fdyn_rms < static),
        'tire_load_peak_ok': bool(fdyn_max < static),
        'fdyn_rms': fdyn_rms,
        'fdyn_max': fdyn_max,
        'static_wheel_load': static,
        'tire_load_margin': static - fdyn_rms,
        'tire_load_peak_margin': static - fdyn_max,
    }


def performance_gain(value: float, reference: float) -> float:
    """
    ``P_g = 1 - |value| / |reference|`` (eq. 11): positive when ``|value|`` is smaller.

    NaN when the reference is zero or either value is not finite.
    """
    value, reference = float(value), float(reference)
    if not (math.isfinite(value) and math.isfinite(reference)) or reference == 0.0:
        return math.nan
    return 1.0 - abs(value) / abs(reference)


def performance_gains(scores, passive_scores) -> dict[str, float]:
    """
    Performance gains of eq. 11 of a run against a reference run on the same road.

    Parameters
    ----------
    scores : mapping of str to float
        The controlled run's scores (at least :data:`BASIC_SCORES`).
    passive_scores : mapping of str to float
        The reference (passive) run's scores, same names.

    Returns
    -------
    dict of str to float
        ``1 - |obj_cont| / |obj_ref|`` (unitless) for each of :data:`BASIC_SCORES`, and for
        ``acc_wk_rms`` when both runs have it. Magnitudes are compared, so ``acc_min``
        (negative) gains when it moves towards zero. NaN when the reference is zero.

    """
    missing = [name for name in BASIC_SCORES
               if name not in scores or name not in passive_scores]
    if missing:
        raise ValueError(f'scores lack {", ".join(missing)}')
    names = BASIC_SCORES + tuple(name for name in EXTRA_OBJECTIVES
                                 if name in scores and name in passive_scores)
    return {name: performance_gain(scores[name], passive_scores[name]) for name in names}


def acceleration_spectrum(acc, fs: float, f_max: float | None = 10.0):
    """
    Single-sided FFT magnitude of the body acceleration (paper Figs. 9-10).

    Parameters
    ----------
    acc : array_like
        Equally spaced body acceleration samples in m/s^2 (1-D).
    fs : float
        Sampling rate in Hz.
    f_max : float or None
        Highest frequency returned in Hz (default 10 Hz, as in the paper); ``None`` for all
        bins up to ``fs / 2``.

    Returns
    -------
    f : numpy.ndarray
        Bin frequencies ``k fs / n`` in Hz from 0 to ``f_max``; the resolution is
        ``1 / duration``.
    magnitude : numpy.ndarray
        Amplitude spectrum in m/s^2: ``|X_k| * 2 / n`` with ``X = rfft(acc)``, except the
        DC bin (and the Nyquist bin of an even ``n``), which are ``|X_k| / n``. So a sine
        ``A sin(2 pi f t)`` with ``f`` on a bin gives ``A`` at ``f``, and a constant ``c``
        gives ``|c|`` at 0 Hz. No window is applied (rectangular), and the mean is not
        removed; a sine between bins leaks into its neighbours.

    """
    x = np.asarray(acc, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise ValueError('the spectrum needs a 1-D signal with samples')
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f'the sampling rate must be positive and finite, got {fs!r} Hz')
    n = x.size
    f = np.fft.rfftfreq(n, 1.0 / fs)
    magnitude = np.abs(np.fft.rfft(x)) * (2.0 / n)
    magnitude[0] /= 2.0
    if n % 2 == 0:
        magnitude[-1] /= 2.0
    if f_max is not None:
        keep = f <= f_max * (1 + 1e-12)
        f, magnitude = f[keep], magnitude[keep]
    return f, magnitude


def window_mask(t, window) -> np.ndarray:
    """Samples with ``start <= t <= end`` (s), within :data:`WINDOW_TOLERANCE`; all for None."""
    t = np.asarray(t, dtype=float)
    if window is None:
        return np.ones(t.shape, dtype=bool)
    start, end = window
    return (t >= start - WINDOW_TOLERANCE) & (t <= end + WINDOW_TOLERANCE)


def sampling_rate(t) -> float:
    """Sampling rate (Hz) of equally spaced times ``t`` (s); ValueError if not uniform."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError('need at least two samples to know the sampling rate')
    spacing = np.diff(t)
    step = (t[-1] - t[0]) / (t.size - 1)
    if not step > 0:
        raise ValueError('sample times must increase')
    worst = float(np.max(np.abs(spacing - step)))
    if not worst <= SPACING_RTOL * step + SPACING_ATOL:
        raise ValueError(f'samples are not uniformly spaced: spacing deviates by up to '
                         f'{worst:.3g} s from the mean {step:.6g} s')
    return 1.0 / step


def full_scores(t, body_acceleration, deflection, tire_load, window, params):
    """
    Every scalar score of a run over a scoring window.

    Parameters
    ----------
    t : array_like
        Sample times in s, uniformly spaced over the window (ValueError otherwise).
    body_acceleration, deflection, tire_load : array_like
        x_c'' (m/s^2), x_c - x_w (m) and F_dyn (N) at ``t``.
    window : (float, float) or None
        Scoring window ``(start, end)`` in s, both ends included with a 1e-9 s tolerance as
        in ``SimResult.window``; ``None`` for the whole run.
    params : suspension_sim.params.PlantParams
        Gives the travel limit and the static wheel load at nominal mass
        (``sprung_mass``, ``unsprung_mass``, ``gravity``).

    Returns
    -------
    dict
        The keys of :data:`SCORES` in its order: :func:`basic_scores`, ``acc_wk_rms``
        (m/s^2, :func:`~suspension_sim.evaluation.weighting.wk_rms` of the windowed acceleration,
        filtered circularly over the window) and :func:`constraint_checks`.

    """
    t = np.asarray(t, dtype=float)
    signals = [np.asarray(x, dtype=float)
               for x in (body_acceleration, deflection, tire_load)]
    if t.ndim != 1 or any(x.shape != t.shape for x in signals):
        raise ValueError('t and the signals must be 1-D arrays of the same length')
    mask = window_mask(t, window)
    if not mask.any():
        raise ValueError('no samples in the scoring window')
    acc, defl, fdyn = (x[mask] for x in signals)
    fs = sampling_rate(t[mask])
    scores = {**basic_scores(acc, defl, fdyn), 'acc_wk_rms': wk_rms(acc, fs)}
    scores.update(constraint_checks(defl, fdyn, params.sprung_mass, params.unsprung_mass,
                                    params.gravity, params.travel_limit))
    return {name: scores[name] for name in SCORES}


def full_score_result(record, params):
    """
    :func:`full_scores` of a :class:`~suspension_sim.evaluation.record.RunRecord` over its window.

    ``params`` is the run's :class:`~suspension_sim.params.PlantParams`.
    """
    return full_scores(record.t, record['body_acceleration'], record['deflection'],
                       record['tire_load'], record.window, params)
