"""
Statistics of paired runs for the atlas: confidence intervals, tests and their correction.

Plain numpy, no scipy (it is a test-only dependency here): Student's t distribution is
computed from the regularised incomplete beta function by its continued fraction.

Every interval is a two-sided 95 % confidence interval of a mean, from Student's t on
``n - 1`` degrees of freedom; a paired comparison is the same interval of the per-seed
differences (the same road seed, plant draw and sensor noise for both sides). Every test
is the matching two-sided one-sample t test of the mean against 0, and a family of tests
is corrected with Holm-Bonferroni (:func:`holm`), which keeps the probability of any false
verdict in the family at most ``alpha`` without assuming the tests are independent.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math
from typing import Mapping, Sequence

import numpy as np

#: The confidence level of every interval, and the family-wise error rate of the verdicts.
LEVEL = 0.95
ALPHA = 1.0 - LEVEL
#: Relative size below which values differ by rounding only (:func:`mean_ci`).
ROUNDING = 1e-12


def _betacf(a: float, b: float, x: float) -> float:
    """Return the continued fraction of the incomplete beta function (modified Lentz)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 500):
        m2 = 2 * m
        for aa in (m * (b - m) * x / ((qam + m2) * (a + m2)),
                   -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))):
            d = 1.0 + aa * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + aa / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def betainc(a: float, b: float, x: float) -> float:
    """Return the regularised incomplete beta function I_x(a, b), 0 <= x <= 1."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
                     + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def t_sf2(t: float, df: float) -> float:
    """Return the two-sided tail probability P(|T| >= |t|) of Student's t on ``df``."""
    if not math.isfinite(t):
        return 0.0 if not math.isnan(t) else math.nan
    return betainc(0.5 * df, 0.5, df / (df + t * t))


@lru_cache(maxsize=256)
def t_quantile(p: float, df: float) -> float:
    """Return the ``p`` quantile (0.5 < p < 1) of Student's t on ``df`` (bisection)."""
    tail = 2.0 * (1.0 - p)
    low, high = 0.0, 1.0
    while t_sf2(high, df) > tail:
        high *= 2.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if t_sf2(mid, df) > tail:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


@dataclass(frozen=True)
class Estimate:
    """
    A mean with its 95 % CI and the two-sided t test of the mean against 0.

    ``half`` is the CI half-width (the ``±`` of every table), ``p`` the test's p-value,
    ``p_holm`` the Holm-adjusted one where the estimate is a verdict of a family (NaN
    otherwise); ``method`` says how the interval was made, with ``n``.
    """

    mean: float
    half: float
    n: int
    std: float
    p: float
    method: str
    p_holm: float = math.nan

    @property
    def low(self) -> float:
        """Return the CI's lower end."""
        return self.mean - self.half

    @property
    def high(self) -> float:
        """Return the CI's upper end."""
        return self.mean + self.half

    def excludes_zero(self) -> bool:
        """Return True when the 95 % CI lies wholly on one side of 0."""
        return self.n >= 2 and (self.low > 0.0 or self.high < 0.0)

    def text(self, digits: int = 3) -> str:
        """``mean ± half`` (the CI), or the mean alone where no interval exists."""
        if not math.isfinite(self.mean):
            return '-'
        if not math.isfinite(self.half):
            return f'{self.mean:.{digits}f}'
        return f'{self.mean:.{digits}f} ± {self.half:.{digits}f}'


def mean_ci(values: Sequence[float], method: str = 'Student t') -> Estimate:
    """
    Return the mean of ``values`` with its 95 % CI and t test against 0.

    Non-finite values are left out (n counts those kept). With n < 2 there is no interval
    (NaN half-width and p). Values equal within rounding (:data:`ROUNDING`) give a
    zero-width interval, and p = 0 unless the mean is 0 within rounding (then 1).
    """
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    n = int(x.size)
    label = f'{method}, n = {n}'
    if n == 0:
        return Estimate(math.nan, math.nan, 0, math.nan, math.nan, label)
    mean = float(np.mean(x))
    if n == 1:
        return Estimate(mean, math.nan, 1, math.nan, math.nan, label)
    std = float(np.std(x, ddof=1))
    # Values equal but for rounding (a difference of two identical runs: 1e-17, not 0) have
    # no spread and, if that small, no mean: they are no evidence of a difference.
    scale = ROUNDING * max(1.0, float(np.max(np.abs(x))))
    if float(np.ptp(x)) <= scale:
        std = 0.0
        mean = 0.0 if abs(mean) <= scale else mean
    half = t_quantile(0.5 + LEVEL / 2.0, n - 1) * std / math.sqrt(n)
    if std == 0.0:
        p = 1.0 if mean == 0.0 else 0.0
    else:
        p = t_sf2(mean / (std / math.sqrt(n)), n - 1)
    return Estimate(mean, half, n, std, p, label)


def paired(a: Mapping, b: Mapping) -> Estimate:
    """
    Return the paired difference ``a - b`` over the keys (road seeds) both have.

    ``a`` and ``b`` map a pairing key to a value; keys only one side has are left out.
    """
    keys = sorted(set(a) & set(b))
    return mean_ci([a[k] - b[k] for k in keys], method='paired Student t')


def difference_in_differences(treated: Mapping, treated_nominal: Mapping, control: Mapping,
                              control_nominal: Mapping) -> Estimate:
    """
    Return ``(treated - treated_nominal) - (control - control_nominal)``, paired by key.

    Each argument maps a pairing key (a road seed) to a score: the treated law's degradation
    from its own nominal minus the control law's, seed by seed; only keys all four have are
    used. Positive: the treated law degrades more.
    """
    keys = sorted(set(treated) & set(treated_nominal) & set(control) & set(control_nominal))
    return mean_ci([(treated[k] - treated_nominal[k]) - (control[k] - control_nominal[k])
                    for k in keys], method='paired difference in differences, Student t')


def holm(pvalues: Sequence[float]) -> list[float]:
    """
    Return the Holm-Bonferroni adjusted p-values, in the order given.

    The k-th smallest of m p-values is multiplied by ``m - k + 1`` (k from 1), the result
    made non-decreasing in that order and capped at 1; a verdict is significant at
    ``alpha`` when its adjusted p is below ``alpha``. NaN p-values (no test) stay NaN and
    do not count in m.
    """
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, np.nan)
    valid = np.flatnonzero(np.isfinite(p))
    m = valid.size
    order = valid[np.argsort(p[valid], kind='stable')]
    running = 0.0
    for k, i in enumerate(order):
        running = max(running, min(1.0, (m - k) * p[i]))
        out[i] = running
    return [float(v) for v in out]


def bimodality_coefficient(values: Sequence[float]) -> float:
    """
    Return Sarle's bimodality coefficient (skew^2 + 1) / kurtosis (NaN for n < 4).

    Sample skewness and excess kurtosis with the usual small-sample corrections; a value
    above 5/9 (that of a uniform distribution) suggests two modes.
    """
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    n = x.size
    if n < 4 or np.std(x) == 0.0:
        return math.nan
    d = x - x.mean()
    m2, m3, m4 = (np.mean(d ** k) for k in (2, 3, 4))
    g1 = m3 / m2 ** 1.5
    g2 = m4 / m2 ** 2 - 3.0
    skew = g1 * math.sqrt(n * (n - 1)) / (n - 2)
    excess = (n - 1) / ((n - 2) * (n - 3)) * ((n + 1) * g2 + 6.0)
    return float((skew ** 2 + 1.0) / (excess + 3.0 * (n - 1) ** 2 / ((n - 2) * (n - 3))))


#: A cell whose coefficient of variation exceeds this is shown as a distribution.
SPREAD_CV = 0.15
#: Sarle's coefficient of a uniform distribution: above it a cell may be bimodal.
BIMODAL_BC = 5.0 / 9.0


def spread_or_bimodal(values: Sequence[float]) -> str:
    """Return 'bimodal', 'spread' or '' for one cell's values (report: show them all)."""
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if x.size < 4:
        return ''
    if bimodality_coefficient(x) > BIMODAL_BC:
        return 'bimodal'
    mean = abs(float(np.mean(x)))
    if mean > 0.0 and float(np.std(x, ddof=1)) / mean > SPREAD_CV:
        return 'spread'
    return ''


def inert(changes: Mapping[tuple, Estimate], relevant: float) -> tuple[bool, str]:
    """
    Decide whether an axis is inert: no change of any controller beyond its CI and relevance.

    Parameters
    ----------
    changes : mapping
        ``(controller, value) -> Estimate`` of the paired change of a score from the nominal
        point, relative to the nominal mean (a fraction), for every value off the nominal.
    relevant : float
        The smallest relative change that counts (a fraction).

    Returns
    -------
    (bool, str)
        Inert or not, and the reason: the largest change, its CI and why it does or does
        not count.

    """
    tested = {k: e for k, e in changes.items() if e.n >= 2 and math.isfinite(e.mean)}
    if not tested:
        return True, 'no paired runs off the nominal point'
    moved = {k: e for k, e in tested.items()
             if e.excludes_zero() and abs(e.mean) >= relevant}
    pool = moved or tested
    (name, value), largest = max(pool.items(), key=lambda item: abs(item[1].mean))
    where = (f'largest change {100 * largest.mean:+.1f} % ± {100 * largest.half:.1f} % '
             f'({name} at {value}; {largest.method})')
    if moved:
        return False, f'moves {len(moved)} of {len(tested)} controller-values; {where}'
    if any(e.excludes_zero() for e in tested.values()):
        return True, (f'no change reaches {100 * relevant:g} % of the nominal value; {where}')
    return True, f'no change beyond its 95 % CI; {where}'
