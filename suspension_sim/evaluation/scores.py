"""
Scores of a run (paper section 2.2, docs/model.md): plain numpy on sampled signals.

- :func:`basic_scores`: the paper's seven time-domain objectives (max, min and rms body
  acceleration; max |deflection| and its standard deviation; max |F_dyn| and rms F_dyn).
- :func:`constraint_checks`: the safety bound on the dynamic tire load (eq. 9) and the travel
  limit (eq. 10), with their margins.
- :func:`performance_gains`: ``P_g = 1 - |obj_cont| / |obj_ref|`` (eq. 11).
- :func:`acceleration_spectrum`: FFT magnitude of the body acceleration over 0-10 Hz
  (paper Figs. 9-10).
- :func:`welch_psd`: Welch power spectral density (beyond the paper: up to wheel hop).
- :func:`~suspension_sim.evaluation.weighting.wk_rms`: ISO 2631-1 Wk-weighted rms acceleration
  (beyond the paper).
- :func:`actuator_scores`: the actuator's effort (rms and peak force, rms power, energy,
  steps in saturation), beyond the paper.
- :func:`full_scores`: all of the scalar ones over a scoring window.
"""

from __future__ import annotations

import math

import numpy as np
from suspension_sim.evaluation import long_records
from suspension_sim.evaluation.streaming import BasicScores, Running
from suspension_sim.evaluation.weighting import bin_spacing, check_sampling_rate, wk_rms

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
    'static_wheel_load': ('N', '(m_c(t) + m_w) g, lowest in the window: the bound of eq. 9'),
    'bound_mass': ('kg', "sprung mass m_c of that bound (the run's own, not the nominal)"),
    'tire_load_margin': ('N', 'static wheel load - rms F_dyn'),
    'tire_load_peak_margin': ('N', 'smallest (m_c(t) + m_w) g - |F_dyn(t)| over the window'),
    'force_rms': ('N', 'rms actuator force (after saturation)'),
    'force_max': ('N', 'maximum |actuator force|'),
    'power_rms': ('W', "rms actuator power |F (x_c' - x_w')|"),
    'energy': ('J', "actuator energy over the window, sum of |F (x_c' - x_w')| dt"),
    'saturated_steps': ('-', 'samples with the force at the actuator limit'),
}

#: The actuator's scores (:func:`actuator_scores`), in report order.
ACTUATOR_SCORES = ('force_rms', 'force_max', 'power_rms', 'energy', 'saturated_steps')

#: A force within this fraction of the limit counts as saturated (the plant clips exactly
#: to the limit; the margin absorbs the float rounding of a recorded value).
SATURATION_RTOL = 1e-9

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
    return float(Running(('rms',)).add(x).rms())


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
        Exactly the keys of :data:`BASIC_SCORES`, in SI units (see :data:`SCORES`): those
        of :class:`~suspension_sim.evaluation.streaming.BasicScores` over the signals as
        one chunk (the batch accumulates the same over blocks of steps).

    """
    signals = [np.asarray(x, dtype=float) for x in (body_acceleration, deflection, tire_load)]
    if signals[0].size == 0:
        raise ValueError('no samples in the scoring window')
    return {name: float(value) for name, value in BasicScores().add(*signals).scores().items()}


def score_result(record) -> dict[str, float]:
    """Return the basic scores of a :class:`~.record.RunRecord` over its window."""
    mask = record.window_mask()
    return basic_scores(record['body_acceleration'][mask], record['deflection'][mask],
                        record['tire_load'][mask])


def constraint_checks(deflection, tire_load, sprung_mass, unsprung_mass: float,
                      gravity: float, travel_limit: float) -> dict[str, float | bool]:
    """
    Return the paper's constraints (eqs. 9 and 10) on a run, with their values and margins.

    Parameters
    ----------
    deflection : array_like
        Suspension deflection x_c - x_w in m.
    tire_load : array_like
        Dynamic tire load F_dyn in N.
    sprung_mass : float or array_like
        m_c in kg: one value, or the run's m_c(t) at the samples of ``tire_load``. The bound
        of eq. 9 is the static wheel load of the mass actually carried, ``(m_c(t) + m_w) g``.
    unsprung_mass : float
        m_w in kg.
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
        stricter check that the tire never leaves the road, sample by sample against
        ``(m_c(t) + m_w) g``; the values ``defl_max`` (m), ``fdyn_rms`` and ``fdyn_max`` (N)
        under their :data:`SCORES` names; the limits ``travel_limit`` (m),
        ``static_wheel_load`` (N, the lowest static load in the window, so the rms check is
        the conservative one for a varying mass) and ``bound_mass`` (kg, its m_c); and the
        margins ``travel_margin`` (m), ``tire_load_margin`` and ``tire_load_peak_margin``
        (N), negative when violated. A NaN in a signal fails its checks.

    """
    defl = np.asarray(deflection, dtype=float)
    fdyn = np.asarray(tire_load, dtype=float)
    if defl.size == 0 or fdyn.size == 0:
        raise ValueError('no samples to check the constraints on')
    defl_max = float(Running(('peak',)).add(defl).peak())
    load = Running(('peak', 'rms')).add(fdyn)
    fdyn_rms, fdyn_max = float(load.rms()), float(load.peak())
    travel_limit = float(travel_limit)
    mass = np.broadcast_to(np.asarray(sprung_mass, dtype=float), fdyn.shape)
    loads = (mass + unsprung_mass) * gravity
    static = float(np.min(loads))
    peak_margin = float(np.min(loads - np.abs(fdyn)))
    return {
        'travel_ok': bool(defl_max <= travel_limit),
        'defl_max': defl_max,
        'travel_limit': travel_limit,
        'travel_margin': travel_limit - defl_max,
        'tire_load_ok': bool(fdyn_rms < static),
        'tire_load_peak_ok': bool(peak_margin > 0.0),
        'fdyn_rms': fdyn_rms,
        'fdyn_max': fdyn_max,
        'static_wheel_load': static,
        'bound_mass': float(np.min(mass)),
        'tire_load_margin': static - fdyn_rms,
        'tire_load_peak_margin': peak_margin,
    }


def actuator_scores(force, relative_velocity, dt: float,
                    force_limit: float) -> dict[str, float]:
    """
    Score the actuator's effort over equally sampled signals (:data:`ACTUATOR_SCORES`).

    Parameters
    ----------
    force : array_like
        Actuator force F after saturation in N, positive pushing body and wheel apart.
    relative_velocity : array_like
        Suspension velocity x_c' - x_w' in m/s at the same samples.
    dt : float
        Sample spacing in s.
    force_limit : float
        The actuator's saturation limit in N.

    Returns
    -------
    dict of str to float
        ``force_rms`` and ``force_max`` (N); ``power_rms`` (W), the rms of the mechanical
        power ``|F (x_c' - x_w')|`` the actuator exchanges with the suspension (taken as a
        magnitude: an actuator that cannot recover energy pays for both signs);
        ``energy`` (J), that power summed over the samples times ``dt``; and
        ``saturated_steps``, the samples with ``|F| >= force_limit`` (a count, as float).

    """
    force = np.asarray(force, dtype=float)
    power = np.abs(force * np.asarray(relative_velocity, dtype=float))
    if force.size == 0:
        raise ValueError('no samples to score the actuator on')
    saturated = np.abs(force) >= force_limit * (1.0 - SATURATION_RTOL)
    effort = Running(('rms', 'peak')).add(force)
    exchanged = Running(('rms', 'total')).add(power)
    return {'force_rms': float(effort.rms()), 'force_max': float(effort.peak()),
            'power_rms': float(exchanged.rms()), 'energy': float(exchanged.total() * dt),
            'saturated_steps': float(np.count_nonzero(saturated))}


def limit_counts(deflection, tire_load, sprung_mass, unsprung_mass: float, gravity: float,
                 travel_limit: float) -> dict[str, int]:
    """
    How often a run reached the plant's limits.

    Parameters
    ----------
    deflection, tire_load : array_like
        x_c - x_w (m) and F_dyn (N) at each sample, along the last axis (a 2-D array: one
        run per row, each counted on its own).
    sprung_mass : float or array_like
        m_c (kg), per sample when it varies: the static load is ``(m_c + m_w) g``.
    unsprung_mass, gravity, travel_limit : float
        m_w (kg), g (m/s^2) and the travel at which the stop is touched (m).

    Returns
    -------
    dict
        ``stop_contacts``: the times ``|x_c - x_w|`` went beyond the travel limit (a
        contact lasting several samples counts once); ``airborne_samples``: the samples
        whose total tire force ``(m_c + m_w) g - F_dyn`` is zero or less (the tire off the
        road; with lift-off modelled, F_dyn stops exactly at the static load). Ints for
        one run, integer arrays for several.

    """
    beyond = np.abs(np.asarray(deflection, dtype=float)) > travel_limit
    entries = beyond[..., 0] + np.count_nonzero(beyond[..., 1:] & ~beyond[..., :-1], axis=-1)
    static = (np.asarray(sprung_mass, dtype=float) + unsprung_mass) * gravity
    airborne = np.count_nonzero(np.asarray(tire_load, dtype=float) >= static, axis=-1)
    if beyond.ndim == 1:
        return {'stop_contacts': int(entries), 'airborne_samples': int(airborne)}
    return {'stop_contacts': entries.astype(np.int64), 'airborne_samples': airborne}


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
    Compute the performance gains of eq. 11 against a reference run on the same road.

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
    check_sampling_rate(fs)
    if long_records.is_long(acc):
        # Only the bins up to f_max, a block at a time (long_records), in bounded memory.
        n = len(acc)
        wanted = n // 2 + 1 if f_max is None else min(n // 2 + 1,
                                                      int(f_max * n / fs * (1 + 1e-9)) + 2)
        f = np.arange(wanted, dtype=int) * bin_spacing(n, fs)      # as rfftfreq
        blocks = long_records.rfft_blocks(acc, bins=wanted)
        spectrum = np.concatenate([bins for _, bins in blocks])
    else:
        x = np.asarray(acc, dtype=float)
        if x.ndim != 1 or x.size == 0:
            raise ValueError('the spectrum needs a 1-D signal with samples')
        n = x.size
        f = np.fft.rfftfreq(n, 1.0 / fs)
        spectrum = np.fft.rfft(x)
    magnitude = np.abs(spectrum) * (2.0 / n)
    magnitude[0] /= 2.0
    if n % 2 == 0 and f.size == n // 2 + 1:
        magnitude[-1] /= 2.0
    if f_max is not None:
        keep = f <= f_max * (1 + 1e-12)
        f, magnitude = f[keep], magnitude[keep]
    return f, magnitude


def welch_psd(x, fs: float, segment: float = 2.0):
    """
    Estimate the one-sided Welch power spectral density of a sampled signal.

    Parameters
    ----------
    x : array_like
        Equally spaced samples (1-D), in some unit U.
    fs : float
        Sampling rate in Hz.
    segment : float
        Segment length in s (Hann window, half overlapping, mean removed per segment);
        shortened to the signal's length. The resolution is ``1 / segment`` Hz.

    Returns
    -------
    f : numpy.ndarray
        Frequencies in Hz, 0 to ``fs / 2``.
    psd : numpy.ndarray
        Density in U^2/Hz, one-sided: its integral over ``f`` is the variance of ``x``
        (within the window's leakage).

    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 8:
        raise ValueError('the spectrum needs a 1-D signal with at least 8 samples')
    check_sampling_rate(fs)
    n = min(x.size, max(8, int(round(segment * fs))))
    hop = n // 2
    window = 0.5 - 0.5 * np.cos(2.0 * math.pi * np.arange(n) / n)   # periodic Hann
    starts = range(0, x.size - n + 1, hop)
    power = np.zeros(n // 2 + 1)
    for start in starts:
        piece = x[start:start + n]
        power += np.abs(np.fft.rfft((piece - piece.mean()) * window)) ** 2
    psd = power / (len(starts) * fs * np.sum(window ** 2))
    psd[1:-1 if n % 2 == 0 else None] *= 2.0    # one-sided: fold the negative frequencies
    return np.fft.rfftfreq(n, 1.0 / fs), psd


def window_mask(t, window) -> np.ndarray:
    """
    Select samples with ``start <= t <= end`` (s), within :data:`WINDOW_TOLERANCE`.

    All samples for ``window`` None.
    """
    t = np.asarray(t, dtype=float)
    if window is None:
        return np.ones(t.shape, dtype=bool)
    start, end = window
    return (t >= start - WINDOW_TOLERANCE) & (t <= end + WINDOW_TOLERANCE)


def sampling_rate(t) -> float:
    """
    Return the sampling rate (Hz) of equally spaced times ``t`` (s).

    ValueError if they are not uniform.
    """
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


def full_scores(t, body_acceleration, deflection, tire_load, window, params, *,
                sprung_mass=None, force=None, relative_velocity=None):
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
        Gives the travel limit, the actuator limit, m_w, g and, when ``sprung_mass`` is not
        given, the nominal m_c.
    sprung_mass : array_like, optional
        The run's m_c(t) in kg at ``t``: the tire-load bound is that of the mass carried.
    force, relative_velocity : array_like, optional
        Actuator force (N) and x_c' - x_w' (m/s) at ``t``, for :func:`actuator_scores`;
        without them those scores are NaN.

    Returns
    -------
    dict
        The keys of :data:`SCORES` in its order: :func:`basic_scores`, ``acc_wk_rms``
        (m/s^2, :func:`~suspension_sim.evaluation.weighting.wk_rms` of the windowed
        acceleration, filtered circularly over the window), :func:`constraint_checks` and
        :func:`actuator_scores`.

    """
    t = np.asarray(t, dtype=float)
    mass = params.sprung_mass if sprung_mass is None else sprung_mass
    optional = [x for x in (force, relative_velocity) if x is not None]
    signals = [np.asarray(x, dtype=float) for x in (
        body_acceleration, deflection, tire_load,
        np.broadcast_to(np.asarray(mass, dtype=float), t.shape), *optional)]
    if t.ndim != 1 or any(x.shape != t.shape for x in signals):
        raise ValueError('t and the signals must be 1-D arrays of the same length')
    mask = window_mask(t, window)
    if not mask.any():
        raise ValueError('no samples in the scoring window')
    acc, defl, fdyn, mass, *optional = (x[mask] for x in signals)
    fs = sampling_rate(t[mask])
    scores = {**basic_scores(acc, defl, fdyn), 'acc_wk_rms': wk_rms(acc, fs)}
    scores.update(constraint_checks(defl, fdyn, mass, params.unsprung_mass,
                                    params.gravity, params.travel_limit))
    if len(optional) == 2:
        scores.update(actuator_scores(*optional, 1.0 / fs, params.actuator_force_limit))
    return {name: scores.get(name, math.nan) for name in SCORES}


#: Marks "the record's own scoring window" (None already means the whole run).
_RECORD = object()


def full_score_result(record, params, window=_RECORD):
    """
    Score a :class:`~suspension_sim.evaluation.record.RunRecord` with :func:`full_scores`.

    ``params`` is the run's :class:`~suspension_sim.params.PlantParams`; ``window``
    (s, s) replaces the record's scoring window, None scores the whole run.
    """
    return full_scores(record.t, record['body_acceleration'], record['deflection'],
                       record['tire_load'], record.window if window is _RECORD else window,
                       params, **record_signals(record))


def record_signals(record) -> dict:
    """Collect the optional signals of :func:`full_scores` a record has."""
    signals = {'sprung_mass': record['sprung_mass']}
    if all(name in record.channels
           for name in ('applied_force', 'body_velocity', 'wheel_velocity')):
        signals['force'] = record['applied_force']
        signals['relative_velocity'] = record['body_velocity'] - record['wheel_velocity']
    return signals
