"""Scores, constraints, gains, spectrum and the ISO 2631-1 Wk weighting on known answers."""

import math

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
from scipy import signal as sps
from suspension_sim.evaluation.scores import (acceleration_spectrum, actuator_scores, BASIC_SCORES,
                                              basic_scores, constraint_checks, full_scores,
                                              performance_gains, rms, sampling_rate, SCORES,
                                              welch_psd, window_mask)
from suspension_sim.evaluation.weighting import wk_gain, wk_rms, wk_weighted
from suspension_sim.params import PlantParams

FS = 1000.0


def sine(amplitude, frequency, duration=10.0, fs=FS, offset=0.0):
    t = np.arange(int(round(duration * fs))) / fs
    return t, offset + amplitude * np.sin(2 * math.pi * frequency * t)


def wk_reference(f):
    """|Wk| from ISO 2631-1 Annex A written as s-polynomials and evaluated by scipy."""
    w = {k: 2 * math.pi * v for k, v in
         {'w1': 0.4, 'w2': 100.0, 'w3': 12.5, 'w4': 12.5, 'w5': 2.37, 'w6': 3.35}.items()}
    q4, q5, q6 = 0.63, 0.91, 0.91
    r2 = math.sqrt(2)
    num = [np.array([1.0, 0, 0]), np.array([w['w2'] ** 2]),
           np.array([1 / w['w3'], 1.0]),
           np.array([1 / w['w5'] ** 2, 1 / (q5 * w['w5']), 1.0]) * (w['w5'] / w['w6']) ** 2]
    den = [np.array([1.0, r2 * w['w1'], w['w1'] ** 2]),
           np.array([1.0, r2 * w['w2'], w['w2'] ** 2]),
           np.array([1 / w['w4'] ** 2, 1 / (q4 * w['w4']), 1.0]),
           np.array([1 / w['w6'] ** 2, 1 / (q6 * w['w6']), 1.0])]
    b, a = np.array([1.0]), np.array([1.0])
    for p in num:
        b = np.polymul(b, p)
    for p in den:
        a = np.polymul(a, p)
    _, h = sps.freqs(b, a, worN=2 * math.pi * np.asarray(f, dtype=float))
    return np.abs(h)


# ISO 2631-1:1997 Table 3, Wk weighting factors (x 1000 in the standard) at the nominal
# one-third-octave frequencies.
ISO_TABLE_WK = [
    (0.1, 0.0312), (0.2, 0.121), (0.5, 0.418), (0.8, 0.477), (1.0, 0.482), (1.6, 0.494),
    (2.0, 0.531), (3.15, 0.804), (4.0, 0.967), (5.0, 1.039), (6.3, 1.054), (8.0, 1.036),
    (10.0, 0.988), (12.5, 0.902), (16.0, 0.768), (25.0, 0.513), (50.0, 0.246),
    (100.0, 0.0887),
]


@pytest.mark.parametrize('f, expected', ISO_TABLE_WK)
def test_wk_gain_matches_the_iso_table(f, expected):
    # The table is rounded to three digits; 0.5 % covers that.
    assert wk_gain(f) == pytest.approx(expected, rel=5e-3)


def test_wk_gain_matches_the_polynomials_and_is_vectorised():
    f = np.logspace(-2, 3, 301)
    gain = wk_gain(f)
    assert gain.shape == f.shape
    assert_allclose(gain, wk_reference(f), rtol=1e-10)
    assert wk_gain(0.0) == 0.0
    assert isinstance(wk_gain(1.0), float)


@pytest.mark.parametrize('frequency', [0.5, 1.0, 2.0, 4.0, 6.3, 8.0, 16.0, 40.0])
def test_wk_rms_of_a_sine(frequency):
    amplitude = 1.7
    _, x = sine(amplitude, frequency, duration=20.0, offset=0.3)
    expected = amplitude / math.sqrt(2) * wk_gain(frequency)
    assert wk_rms(x, FS) == pytest.approx(expected, rel=1e-2)


def test_wk_rms_of_a_sine_between_bins_is_within_one_percent():
    amplitude, frequency = 2.0, 5.123
    _, x = sine(amplitude, frequency, duration=60.0)
    assert wk_rms(x, FS) == pytest.approx(amplitude / math.sqrt(2) * wk_gain(frequency),
                                          rel=1e-2)


def test_wk_weighting_removes_a_constant_and_keeps_the_shape():
    _, x = sine(1.0, 4.0, duration=2.0, offset=5.0)
    y = wk_weighted(x, FS)
    assert y.shape == x.shape
    assert abs(np.mean(y)) < 1e-12
    assert wk_rms(np.full(1000, 3.0), FS) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize('bad', [{'signal': [], 'fs': FS}, {'signal': [1.0, 2.0], 'fs': 0.0},
                                 {'signal': [1.0, 2.0], 'fs': math.nan}])
def test_wk_refuses_empty_signals_and_bad_rates(bad):
    with pytest.raises(ValueError):
        wk_rms(**bad)


@pytest.mark.parametrize('amplitude', [0.5, 3.0])
def test_sine_rms_and_basic_scores(amplitude):
    _, x = sine(amplitude, 2.0)
    scores = basic_scores(x, x, x)
    assert tuple(scores) == BASIC_SCORES
    assert scores['acc_rms'] == pytest.approx(amplitude / math.sqrt(2), rel=1e-9)
    assert scores['fdyn_rms'] == pytest.approx(amplitude / math.sqrt(2), rel=1e-9)
    assert scores['acc_max'] == pytest.approx(amplitude, rel=1e-9)
    assert scores['acc_min'] == pytest.approx(-amplitude, rel=1e-9)
    assert scores['defl_std'] == pytest.approx(amplitude / math.sqrt(2), rel=1e-9)


def test_step_max_and_std_of_a_known_signal():
    step = np.r_[np.zeros(300), np.full(700, 2.5)]
    scores = basic_scores(-step, step - 1.0, -step)
    assert scores['acc_max'] == 0.0 and scores['acc_min'] == -2.5
    assert scores['fdyn_max'] == 2.5
    assert scores['defl_max'] == 1.5
    # 30 % at 0 and 70 % at 2.5: std = 2.5 sqrt(0.3 * 0.7), whatever the offset.
    assert scores['defl_std'] == pytest.approx(2.5 * math.sqrt(0.21), rel=1e-12)
    assert rms([3.0, -4.0]) == pytest.approx(math.sqrt(12.5))


def test_basic_scores_refuses_an_empty_window():
    with pytest.raises(ValueError, match='no samples'):
        basic_scores([], [], [])


@pytest.mark.parametrize('amplitude, frequency, duration', [
    (1.0, 1.5, 10.0), (0.25, 4.0, 2.0), (2.0, 9.5, 4.0)])
def test_spectrum_peak_of_a_sine(amplitude, frequency, duration):
    _, x = sine(amplitude, frequency, duration)
    f, magnitude = acceleration_spectrum(x, FS)
    assert f[0] == 0.0 and f[-1] == pytest.approx(10.0)
    assert_allclose(np.diff(f), 1.0 / duration)
    peak = int(np.argmax(magnitude))
    assert f[peak] == pytest.approx(frequency)
    assert magnitude[peak] == pytest.approx(amplitude, rel=1e-9)
    others = np.delete(magnitude, peak)
    assert np.max(others) < 1e-9 * amplitude


def test_spectrum_of_a_constant_and_at_nyquist():
    f, magnitude = acceleration_spectrum(np.full(100, -0.7), FS, f_max=None)
    assert f[-1] == FS / 2
    assert magnitude[0] == pytest.approx(0.7)
    assert_allclose(magnitude[1:], 0.0, atol=1e-12)
    alternating = 0.4 * (-1.0) ** np.arange(100)
    assert acceleration_spectrum(alternating, FS, None)[1][-1] == pytest.approx(0.4)


def two_runs(factor):
    _, acc = sine(2.0, 1.0)
    _, defl = sine(0.02, 1.0)
    _, fdyn = sine(500.0, 1.0)
    ref = basic_scores(acc - 0.5, defl, fdyn)
    ref['acc_wk_rms'] = 1.2
    ctl = basic_scores(factor * (acc - 0.5), factor * defl, factor * fdyn)
    ctl['acc_wk_rms'] = 1.2 * factor
    return ctl, ref


@pytest.mark.parametrize('factor, gain', [(0.5, 0.5), (1.0, 0.0), (2.0, -1.0)])
def test_performance_gains_of_a_scaled_run(factor, gain):
    ctl, ref = two_runs(factor)
    gains = performance_gains(ctl, ref)
    assert set(gains) == set(BASIC_SCORES) | {'acc_wk_rms'}
    assert_allclose(list(gains.values()), gain, rtol=1e-12, atol=1e-12)


def test_performance_gains_use_magnitudes_and_are_nan_safe():
    ctl, ref = two_runs(0.5)
    assert ref['acc_min'] < 0
    ref['defl_std'] = 0.0
    del ctl['acc_wk_rms']
    gains = performance_gains(ctl, ref)
    assert 'acc_wk_rms' not in gains
    assert math.isnan(gains['defl_std'])
    assert gains['acc_min'] == pytest.approx(0.5)
    with pytest.raises(ValueError, match='acc_rms'):
        performance_gains({k: v for k, v in ctl.items() if k != 'acc_rms'}, ref)


# m_c + m_w = 100 kg, g = 10 m/s^2: static wheel load 1000 N; travel limit 0.05 m.
CHECK = {'sprung_mass': 80.0, 'unsprung_mass': 20.0, 'gravity': 10.0, 'travel_limit': 0.05}


@pytest.mark.parametrize('defl_peak, fdyn_amp, travel_ok, rms_ok, peak_ok', [
    (0.04, 1000.0, True, True, False),       # rms 707 N < 1000 N but peak 1000 N is not
    (0.05, 900.0, True, True, True),         # exactly at the travel limit is allowed
    (0.0501, 1500.0, False, False, False),   # rms 1061 N over the bound
])
def test_constraint_checks_on_crafted_signals(defl_peak, fdyn_amp, travel_ok, rms_ok,
                                              peak_ok):
    _, fdyn = sine(fdyn_amp, 2.0)
    defl = np.linspace(-defl_peak, 0.5 * defl_peak, fdyn.size)
    checks = constraint_checks(defl, fdyn, **CHECK)
    assert checks['travel_ok'] is travel_ok
    assert checks['tire_load_ok'] is rms_ok
    assert checks['tire_load_peak_ok'] is peak_ok
    assert checks['static_wheel_load'] == pytest.approx(1000.0)
    assert checks['travel_margin'] == pytest.approx(0.05 - defl_peak)
    assert checks['tire_load_margin'] == pytest.approx(1000.0 - fdyn_amp / math.sqrt(2),
                                                       rel=1e-9)
    assert checks['tire_load_peak_margin'] == pytest.approx(1000.0 - fdyn_amp, rel=1e-9)
    assert checks['defl_max'] == pytest.approx(defl_peak)


def test_tire_load_bound_follows_the_sprung_mass_carried():
    # 950 N peak: over the bound of 80 kg (1000 N at g = 10 with 20 kg unsprung)? No;
    # 1100 N at t > 0.5 s: over the light bound, inside the heavy one (1400 N).
    t = np.arange(1000) / FS
    fdyn = np.where(t < 0.5, 950.0, 1100.0)
    mass = np.where(t < 0.5, 80.0, 120.0)
    light = constraint_checks(np.zeros_like(t), fdyn, **CHECK)
    carried = constraint_checks(np.zeros_like(t), fdyn, **{**CHECK, 'sprung_mass': mass})
    assert not light['tire_load_peak_ok'] and carried['tire_load_peak_ok']
    assert carried['tire_load_peak_margin'] == pytest.approx(50.0)     # 1000 - 950 at t < 0.5
    assert carried['static_wheel_load'] == pytest.approx(1000.0)      # lowest in the window
    assert carried['bound_mass'] == 80.0
    heavy = constraint_checks(np.zeros(3), np.full(3, 1100.0), **{**CHECK, 'sprung_mass': 120.0})
    assert heavy['static_wheel_load'] == pytest.approx(1400.0) and heavy['tire_load_ok']


def test_actuator_scores_on_known_signals():
    t = np.arange(2000) / FS
    force = 1000.0 * np.sin(2 * math.pi * 2.0 * t)
    velocity = np.full_like(t, 0.1)
    force[:10] = 2000.0                  # ten samples at the limit
    scores = actuator_scores(force, velocity, 1.0 / FS, 2000.0)
    assert scores['saturated_steps'] == 10
    assert scores['force_max'] == 2000.0
    assert scores['force_rms'] == pytest.approx(rms(force))
    assert scores['power_rms'] == pytest.approx(0.1 * rms(force))
    # Energy: |F v| summed times dt, so a force against the motion costs too.
    assert scores['energy'] == pytest.approx(np.sum(np.abs(force)) * 0.1 / FS)
    assert actuator_scores(-force, velocity, 1.0 / FS, 2000.0) == scores


def test_full_scores_without_the_actuator_signals_say_nan():
    t = np.arange(100) / FS
    x = np.zeros_like(t)
    scores = full_scores(t, x, x, x, None, PlantParams())
    assert all(math.isnan(scores[name]) for name in ('force_rms', 'energy', 'saturated_steps'))
    given = full_scores(t, x, x, x, None, PlantParams(), force=np.full_like(t, 2000.0),
                        relative_velocity=x)
    assert given['saturated_steps'] == 100 and given['power_rms'] == 0.0


def test_welch_psd_integrates_to_the_variance_and_finds_the_peak():
    t, x = sine(2.0, 13.0, duration=20.0)
    x = x + np.random.default_rng(3).standard_normal(t.size) * 0.1
    f, psd = welch_psd(x, FS)
    assert f[np.argmax(psd)] == pytest.approx(13.0, abs=0.5)
    assert np.sum(psd) * (f[1] - f[0]) == pytest.approx(np.var(x), rel=0.02)
    reference_f, reference = sps.welch(x, FS, nperseg=2000)
    assert_allclose(f, reference_f)
    assert_allclose(psd, reference, rtol=1e-9, atol=1e-12)


def test_constraint_checks_fail_on_nan():
    checks = constraint_checks([0.0, math.nan], [0.0, 1.0], **CHECK)
    assert checks['travel_ok'] is False
    assert checks['tire_load_ok'] is True


def test_window_selects_exactly_the_inclusive_range():
    t = np.arange(1001) * 1e-3
    mask = window_mask(t, (0.2, 0.5))
    assert mask.sum() == 301
    assert t[mask][0] == pytest.approx(0.2) and t[mask][-1] == pytest.approx(0.5)
    assert_array_equal(np.flatnonzero(mask), np.arange(200, 501))
    # A bound between samples neither gains nor loses one.
    assert_array_equal(np.flatnonzero(window_mask(t, (0.2004, 0.5006))), np.arange(201, 501))
    assert window_mask(t, None).all()


def test_full_scores_over_a_window():
    params = PlantParams()
    t = np.arange(20001) / FS
    acc = np.where(t < 5.0, 50.0, 3.0 * np.sin(2 * math.pi * 5.0 * t))
    defl = np.where(t < 5.0, 1.0, 0.01)
    fdyn = np.where(t < 5.0, 1e4, 200.0)
    scores = full_scores(t, acc, defl, fdyn, (5.0, 15.0 - 1e-3), params)
    assert list(scores) == list(SCORES)
    assert scores['acc_max'] == pytest.approx(3.0, rel=1e-6)
    assert scores['acc_rms'] == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)
    assert scores['acc_wk_rms'] == pytest.approx(3.0 / math.sqrt(2) * wk_gain(5.0), rel=1e-9)
    assert scores['defl_max'] == 0.01 and scores['defl_std'] == pytest.approx(0.0, abs=1e-15)
    assert scores['fdyn_max'] == 200.0 and scores['fdyn_rms'] == pytest.approx(200.0)
    assert scores['travel_ok'] and scores['tire_load_ok'] and scores['tire_load_peak_ok']
    assert scores['static_wheel_load'] == pytest.approx(params.static_wheel_load)
    assert scores['travel_limit'] == params.travel_limit
    whole = full_scores(t, acc, defl, fdyn, None, params)
    assert whole['acc_max'] == 50.0 and not whole['travel_ok'] and not whole['tire_load_ok']


def test_full_scores_refuses_non_uniform_sampling():
    t = np.arange(1000) / FS
    t[500:] += 0.5e-3
    x = np.zeros_like(t)
    with pytest.raises(ValueError, match='uniformly'):
        full_scores(t, x, x, x, (0.0, 2.0), PlantParams())
    # Outside the window the gap does not matter.
    full_scores(t, x, x, x, (0.0, 0.4), PlantParams())


@pytest.mark.parametrize('t, message', [
    (np.array([0.0]), 'two samples'), (np.array([0.0, 0.0, 0.0]), 'increase'),
    (np.array([0.0, 1e-3, 2.1e-3]), 'uniformly')])
def test_sampling_rate_refusals(t, message):
    with pytest.raises(ValueError, match=message):
        sampling_rate(t)


def test_sampling_rate_accepts_nanosecond_time_stamps():
    t = np.round(np.arange(5000) * 1e-3 * 1e9) * 1e-9 + 1234.0
    assert sampling_rate(t) == pytest.approx(1000.0, rel=1e-9)


def test_full_scores_refuses_mismatched_lengths_and_empty_windows():
    t = np.arange(10) / FS
    with pytest.raises(ValueError, match='same length'):
        full_scores(t, np.zeros(9), np.zeros(10), np.zeros(10), None, PlantParams())
    with pytest.raises(ValueError, match='no samples'):
        full_scores(t, t, t, t, (1.0, 2.0), PlantParams())


def test_full_scores_of_ten_minutes_at_one_kilohertz():
    # Timing is measured by benchmarks, not asserted; this checks a long run scores right.
    rng = np.random.default_rng(1)
    n = 600_000
    t = np.arange(n) / FS
    acc, defl, fdyn = rng.standard_normal((3, n)) * [[1.0], [0.01], [300.0]]
    scores = full_scores(t, acc, defl, fdyn, None, PlantParams())
    assert scores['acc_rms'] == pytest.approx(1.0, rel=0.01)
    assert scores['fdyn_rms'] == pytest.approx(300.0, rel=0.01)
    # White noise through Wk: the weighted rms is well below the raw one, and positive.
    assert 0.1 < scores['acc_wk_rms'] < scores['acc_rms']
