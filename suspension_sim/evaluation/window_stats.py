"""
Every scalar score of :func:`~suspension_sim.evaluation.scores.full_scores`, accumulated.

A recorded run is scored chunk by chunk (:mod:`~suspension_sim.evaluation.bag_stream`):
:class:`WindowStats` keeps, for one scoring window, the running statistics of every score
(:class:`~suspension_sim.evaluation.streaming.Running`, compensated across chunks) and the
sample spacing; the Wk-weighted rms, an FFT over the window, is computed at the end from
the window's body acceleration (:meth:`WindowStats.scores`). :class:`MassTrace` describes
the sprung-mass schedule as :func:`~suspension_sim.evaluation.analysis.describe_mass` does,
sample by sample. Plain numpy, the same operations as the whole-record functions on each
sample, so the scores equal theirs to the rounding of the sums.
"""

from __future__ import annotations

import math

import numpy as np
from suspension_sim.evaluation.scores import (SATURATION_RTOL, SCORES, SPACING_ATOL,
                                              SPACING_RTOL, window_mask)
from suspension_sim.evaluation.streaming import BasicScores, Running
from suspension_sim.evaluation.weighting import wk_rms
from suspension_sim.params import MassSchedule


class WindowStats:
    """
    The statistics of :func:`~suspension_sim.evaluation.scores.full_scores` over a window.

    Parameters
    ----------
    window : (float, float) or None
        The scoring window (s, s), both ends included as by
        :func:`~suspension_sim.evaluation.scores.window_mask`; None for every sample.
    params : suspension_sim.params.PlantParams
        The plant (m_w, g, the travel and actuator limits).
    actuator : bool
        Whether the samples carry the actuator force and both velocities.

    """

    def __init__(self, window, params, actuator: bool) -> None:
        self.window = window
        self.params = params
        self.actuator = actuator
        self.basic = BasicScores()
        self.loads = Running(('min',))
        self.peak_margin = Running(('min',))
        self.mass = Running(('min',))
        self.effort = Running(('rms', 'peak'))
        self.exchanged = Running(('rms', 'total'))
        self.saturated = 0
        self.count = 0
        self.first: int | None = None       # index of the first sample inside, among all
        self.span: tuple[float, float] | None = None
        self.spacing = (math.inf, -math.inf)

    def add(self, start: int, t: np.ndarray, channels: dict[str, np.ndarray]) -> None:
        """Add samples ``start``, ``start + 1``... of the run: times ``t`` (s), channels."""
        inside = window_mask(t, self.window)
        if not inside.any():
            return
        if not inside.all():
            t = t[inside]
            channels = {name: channels[name][inside] for name in self._used(channels)}
        if self.first is None:
            self.first = start + int(np.argmax(inside))
            self.span = (float(t[0]), float(t[0]))
        spacing = np.diff(np.concatenate(([self.span[1]], t)) if self.count else t)
        if spacing.size:
            self.spacing = (min(self.spacing[0], float(np.min(spacing))),
                            max(self.spacing[1], float(np.max(spacing))))
        self.span = (self.span[0], float(t[-1]))
        self.count += t.size
        p = self.params
        acc, defl, fdyn = (channels[name] for name in ('body_acceleration', 'deflection',
                                                       'tire_load'))
        mass = channels['sprung_mass']
        self.basic.add(acc, defl, fdyn)
        loads = (mass + p.unsprung_mass) * p.gravity
        self.loads.add(loads)
        self.peak_margin.add(loads - np.abs(fdyn))
        self.mass.add(mass)
        if self.actuator:
            force = channels['applied_force']
            relative = channels['body_velocity'] - channels['wheel_velocity']
            self.effort.add(force)
            self.exchanged.add(np.abs(force * relative))
            self.saturated += int(np.count_nonzero(
                np.abs(force) >= p.actuator_force_limit * (1.0 - SATURATION_RTOL)))

    def _used(self, channels: dict[str, np.ndarray]) -> list[str]:
        names = ['body_acceleration', 'deflection', 'tire_load', 'sprung_mass']
        return names + (['applied_force', 'body_velocity', 'wheel_velocity']
                        if self.actuator else [])

    def sampling_rate(self) -> float:
        """
        Return the sampling rate (Hz), as :func:`~.scores.sampling_rate` of the window's times.

        The largest deviation of a spacing from the mean is that of the smallest or the
        largest spacing (the rounded difference is monotonic), so both suffice.
        """
        if self.count < 2:
            raise ValueError('need at least two samples to know the sampling rate')
        step = (self.span[1] - self.span[0]) / (self.count - 1)
        if not step > 0:
            raise ValueError('sample times must increase')
        worst = max(abs(self.spacing[0] - step), abs(self.spacing[1] - step))
        if not worst <= SPACING_RTOL * step + SPACING_ATOL:
            raise ValueError(f'samples are not uniformly spaced: spacing deviates by up to '
                             f'{worst:.3g} s from the mean {step:.6g} s')
        return 1.0 / step

    def scores(self, acceleration: np.ndarray) -> dict:
        """
        Return :func:`~.scores.full_scores` over the window (ValueError as it raises).

        ``acceleration`` is the window's body acceleration (m/s^2), for the Wk-weighted rms.
        """
        if not self.count:
            raise ValueError('no samples in the scoring window')
        fs = self.sampling_rate()
        p = self.params
        scores = {name: float(v) for name, v in self.basic.scores().items()}
        scores['acc_wk_rms'] = wk_rms(acceleration, fs)
        defl_max, fdyn_rms = scores['defl_max'], scores['fdyn_rms']
        static = float(self.loads.minimum())
        peak_margin = float(self.peak_margin.minimum())
        travel_limit = float(p.travel_limit)
        scores.update({
            'travel_ok': bool(defl_max <= travel_limit), 'travel_limit': travel_limit,
            'travel_margin': travel_limit - defl_max,
            'tire_load_ok': bool(fdyn_rms < static),
            'tire_load_peak_ok': bool(peak_margin > 0.0), 'static_wheel_load': static,
            'bound_mass': float(self.mass.minimum()), 'tire_load_margin': static - fdyn_rms,
            'tire_load_peak_margin': peak_margin})
        if self.actuator:
            scores.update({'force_rms': float(self.effort.rms()),
                           'force_max': float(self.effort.peak()),
                           'power_rms': float(self.exchanged.rms()),
                           'energy': float(self.exchanged.total() * (1.0 / fs)),
                           'saturated_steps': float(self.saturated)})
        return {name: scores.get(name, math.nan) for name in SCORES}


class MassTrace:
    """
    The sprung-mass schedule of a run, described sample by sample as ``describe_mass``.

    :meth:`add` takes the samples in order (times in s, masses in kg); :meth:`describe`
    returns the text :func:`~suspension_sim.evaluation.analysis.describe_mass` returns on
    all of them. A ramp is a run of changes on consecutive samples whose slopes are all
    within ``rtol = 1e-6`` of the first change's (an unchanged sample between two changes
    has slope 0, never close to a nonzero one).
    """

    def __init__(self) -> None:
        self.count = 0
        self.first = self.last = math.nan
        self.low = math.inf
        self.high = -math.inf
        self.constant = True
        self.changes = 0
        self.start_t = self.end_t = self.step_t = math.nan
        self.last_change = -1
        self.slope0 = math.nan
        self.ramp = True
        self._prev: tuple[float, float] | None = None     # the last sample (t, mass)

    def add(self, t: np.ndarray, mass: np.ndarray) -> None:
        """Add the next samples: times ``t`` (s) and masses ``mass`` (kg)."""
        if not mass.size:
            return
        if not self.count:
            self.first = float(mass[0])
        self.low = float(np.minimum(self.low, np.min(mass)))
        self.high = float(np.maximum(self.high, np.max(mass)))
        self.constant = self.constant and bool(np.all(mass == self.first))
        if self._prev is not None:
            t_all = np.concatenate(([self._prev[0]], t))
            m_all = np.concatenate(([self._prev[1]], mass))
        else:
            t_all, m_all = t, mass
        offset = self.count - (self._prev is not None)     # index of m_all[0] in the run
        changed = np.flatnonzero(np.diff(m_all) != 0.0)
        if changed.size:
            with np.errstate(all='ignore'):
                slopes = (np.diff(m_all[changed[0]:changed[-1] + 2])
                          / np.diff(t_all[changed[0]:changed[-1] + 2]))
            index = changed + offset
            if not self.changes:
                self.start_t = float(t_all[changed[0]])
                self.step_t = float(t_all[changed[0] + 1])
                self.slope0 = float(slopes[0])
            else:
                self.ramp = self.ramp and bool(index[0] == self.last_change + 1)
            self.ramp = (self.ramp and bool(np.all(np.diff(index) == 1))
                         and bool(np.isclose(slopes, self.slope0, rtol=1e-6, atol=0.0).all()))
            self.changes += int(changed.size)
            self.last_change = int(index[-1])
            self.end_t = float(t_all[changed[-1] + 1])
        self.count += mass.size
        self.last = float(mass[-1])
        self._prev = (float(t[-1]), float(mass[-1]))

    def describe(self) -> str:
        """Return the schedule's text (``describe_mass`` of every sample added)."""
        if not self.count:
            return 'unknown'
        if self.constant:
            return MassSchedule('constant', self.first, self.first).describe()
        if self.changes == 1:
            return MassSchedule('step', self.first, self.last, self.step_t).describe()
        # m before the first change equals the first sample, and after the last the last,
        # unless NaN: what describe_mass's two comparisons then check.
        if self.ramp and self.first == self.first and self.last == self.last:
            return MassSchedule('ramp', self.first, self.last, self.start_t,
                                self.end_t).describe()
        return f'{self.low:g}..{self.high:g} kg, varying'
