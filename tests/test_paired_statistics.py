"""
The atlas's statistics (suspension_sim.evaluation.paired_statistics) against scipy and hand cases.

scipy is an independent implementation of Student's t here (the module has its own, from
the incomplete beta function); the Holm-Bonferroni case and the difference in differences
are worked by hand.
"""

import math

import numpy as np
import pytest
from scipy import special, stats
from suspension_sim.evaluation.paired_statistics import (
    betainc, bimodality_coefficient, difference_in_differences, Estimate, holm, inert, mean_ci,
    paired, spread_or_bimodal, t_quantile, t_sf2)


def test_student_t_matches_scipy():
    for a, b, x in ((0.5, 0.5, 0.3), (2.0, 5.0, 0.9), (9.5, 0.5, 0.99), (30.0, 0.5, 0.1)):
        assert betainc(a, b, x) == pytest.approx(special.betainc(a, b, x), rel=1e-10)
    for df in (1, 3, 19, 100):
        for t in (0.1, 1.0, 2.5, 8.0):
            assert t_sf2(t, df) == pytest.approx(2.0 * stats.t.sf(t, df), rel=1e-9)
        assert t_quantile(0.975, df) == pytest.approx(stats.t.ppf(0.975, df), rel=1e-9)


def test_mean_ci_is_the_student_t_interval_and_test():
    x = np.array([1.2, 0.7, 1.9, 1.1, 0.4, 1.6, 1.3])
    e = mean_ci(list(x) + [math.nan])       # a NaN is left out
    low, high = stats.t.interval(0.95, x.size - 1, loc=x.mean(), scale=stats.sem(x))
    assert e.n == 7 and e.mean == pytest.approx(x.mean())
    assert (e.low, e.high) == (pytest.approx(low), pytest.approx(high))
    assert e.p == pytest.approx(stats.ttest_1samp(x, 0.0).pvalue)
    assert 'n = 7' in e.method and e.text() == f'{x.mean():.3f} ± {e.half:.3f}'
    one = mean_ci([2.0])
    assert one.n == 1 and math.isnan(one.half) and one.text() == '2.000'
    assert mean_ci([0.5, 0.5, 0.5]).p == 0.0 and mean_ci([0.0, 0.0]).p == 1.0
    # The difference of two identical runs is 0 but for rounding: no evidence of anything.
    rounding = mean_ci([1e-17, -2e-17, 3e-17, 0.0])
    assert (rounding.mean, rounding.half, rounding.p) == (0.0, 0.0, 1.0)
    assert not rounding.excludes_zero()


def test_holm_bonferroni_on_a_hand_case():
    # Sorted: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03, 0.03 x 2 = 0.06, 0.04 x 1 = 0.04 -> 0.06
    # (the adjusted values never decrease along the sorted order). NaN: no test, not in m.
    assert holm([0.01, 0.04, 0.03, 0.005, math.nan]) == pytest.approx(
        [0.03, 0.06, 0.06, 0.02, math.nan], nan_ok=True)
    assert holm([0.5, 0.6]) == [1.0, 1.0]      # capped at 1
    assert holm([0.04]) == [0.04]              # one test: unchanged
    # Holm rejects what Bonferroni does and more: 0.012 x 4 > 0.05 but x 3 is not.
    adjusted = holm([0.001, 0.012, 0.013, 0.2])
    assert [p < 0.05 for p in adjusted] == [True, True, True, False]


def test_difference_in_differences_on_a_known_case():
    # TDANNC degrades by 0.30 from its nominal, TDC by 0.10: DiD = +0.20, whatever each
    # seed's common road effect (it cancels in the pairing); the per-seed scatter d has
    # mean 0 exactly, so the estimate is 0.20 and its CI half-width t s / sqrt(n).
    rng = np.random.default_rng(5)
    n = 20
    road = rng.normal(0.0, 0.5, n)              # large, shared by every law on a seed
    d = rng.normal(0.0, 0.02, n)
    d -= d.mean()
    seeds = range(n)
    a0 = {k: 0.5 + road[k] for k in seeds}
    a = {k: 0.8 + road[k] + d[k] for k in seeds}
    b0 = {k: 0.9 + road[k] for k in seeds}
    b = {k: 1.0 + road[k] for k in seeds}
    b[99] = 5.0                                 # a seed only one side has is left out
    e = difference_in_differences(a, a0, b, b0)
    assert e.n == n and e.mean == pytest.approx(0.20, abs=1e-12)
    assert e.half == pytest.approx(stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / math.sqrt(n))
    assert e.excludes_zero() and e.p < 1e-10 and 'difference in differences' in e.method
    # Unpaired, the road's scatter would swamp the effect: the pairing is what decides.
    assert paired(a, a0).half < 0.05 < stats.sem([a[k] for k in seeds]) * 2


def test_bimodality_and_spread_flags():
    rng = np.random.default_rng(1)
    two = np.concatenate([rng.normal(3.0, 0.2, 10), rng.normal(15.0, 0.5, 10)])
    assert bimodality_coefficient(two) > 5 / 9 and spread_or_bimodal(two) == 'bimodal'
    tight = rng.normal(1.0, 0.01, 20)
    assert bimodality_coefficient(tight) < 5 / 9 and spread_or_bimodal(tight) == ''
    skewed = rng.normal(1.0, 0.3, 200)
    assert spread_or_bimodal(skewed) == 'spread'
    assert math.isnan(bimodality_coefficient([1.0, 2.0, 3.0]))


def _est(mean, half, n=20):
    return Estimate(mean, half, n, half, 0.01 if abs(mean) > half else 0.5, f'paired, n = {n}')


def test_inert_axis_flag():
    relevant = 0.02
    # Within the CI: inert, and the reason says so.
    flag, why = inert({('tdc', 1.0): _est(0.015, 0.03), ('pid', 1.0): _est(-0.01, 0.02)},
                      relevant)
    assert flag and 'no change beyond its 95 % CI' in why and 'tdc at 1.0' in why
    # Beyond the CI but below the relevant size: still inert, with that reason.
    flag, why = inert({('tdc', 1.0): _est(0.005, 0.001)}, relevant)
    assert flag and 'reaches 2 %' in why
    # One law moved beyond its CI by more than 2 %: not inert.
    flag, why = inert({('tdc', 1.0): _est(0.005, 0.001), ('tdannc', 2.0): _est(-0.3, 0.05)},
                      relevant)
    assert not flag and 'moves 1 of 2' in why and 'tdannc at 2.0' in why
    assert inert({}, relevant) == (True, 'no paired runs off the nominal point')
