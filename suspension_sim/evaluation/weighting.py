"""
ISO 2631-1:1997 frequency weighting Wk (vertical whole-body vibration), plain numpy.

The weighting is the analogue filter of ISO 2631-1 Annex A, the product of

- band limiting: 2nd-order Butterworth high-pass at ``f1`` and low-pass at ``f2``,
  ``H_h(s) = s^2 / (s^2 + sqrt(2) w1 s + w1^2)`` and
  ``H_l(s) = w2^2 / (s^2 + sqrt(2) w2 s + w2^2)``;
- the acceleration-velocity transition
  ``H_t(s) = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)``;
- the upward step
  ``H_s(s) = (1 + s / (Q5 w5) + s^2 / w5^2) / (1 + s / (Q6 w6) + s^2 / w6^2) * (w5 / w6)^2``,

with ``w_i = 2 pi f_i`` and, for Wk, ``f1 = 0.4 Hz``, ``f2 = 100 Hz``, ``f3 = f4 = 12.5 Hz``,
``Q4 = 0.63``, ``f5 = 2.37 Hz``, ``Q5 = 0.91``, ``f6 = 3.35 Hz``, ``Q6 = 0.91`` (the scores
of docs/model.md). The weighting goes beyond the paper, which only looks at the 4-10 Hz band.

Signals are weighted in the frequency domain: the record's discrete Fourier transform is
multiplied by ``H(j 2 pi f)`` at each bin and transformed back. That treats the record as
one period of a periodic signal (circular filtering, no start-up transient); since
``H(0) = 0`` the weighted signal always has zero mean, whatever the input's mean. So the
weighting needs the whole record (a batch records the body acceleration for it): a causal
filter streamed over chunks would give another value (its start-up transient, no wrap).
A record longer than :data:`~suspension_sim.evaluation.long_records.LONG_RECORD` samples
(an array, or a :class:`~suspension_sim.evaluation.long_records.SampleFile` on disk) is
transformed a block of bins at a time instead, and its rms taken from the weighted bins
(Parseval's theorem), so its memory does not grow with its length.
"""

from __future__ import annotations

import math

import numpy as np
from suspension_sim.evaluation import long_records
from suspension_sim.evaluation.streaming import Running

#: Wk parameters of ISO 2631-1:1997 Table A.2: frequencies in Hz, quality factors unitless.
WK = {
    'f1': 0.4, 'f2': 100.0,
    'f3': 12.5, 'f4': 12.5, 'q4': 0.63,
    'f5': 2.37, 'q5': 0.91, 'f6': 3.35, 'q6': 0.91,
}


#: Frequency bins whose response :func:`wk_weighted` computes at once.
RESPONSE_BLOCK = 1 << 16


def wk_response(f) -> np.ndarray:
    """
    Complex frequency response ``H(j 2 pi f)`` of the Wk weighting.

    Parameters
    ----------
    f : array_like
        Frequencies in Hz (any shape; negative frequencies give the complex conjugate).

    Returns
    -------
    numpy.ndarray
        Complex, unitless, same shape as ``f``. ``H(0) = 0``.

    """
    s = 2j * math.pi * np.asarray(f, dtype=float)
    w1, w2, w3, w4, w5, w6 = (2 * math.pi * WK[k] for k in ('f1', 'f2', 'f3', 'f4', 'f5', 'f6'))
    q4, q5, q6 = WK['q4'], WK['q5'], WK['q6']
    root2 = math.sqrt(2.0)
    high_pass = s * s / (s * s + root2 * w1 * s + w1 * w1)
    low_pass = w2 * w2 / (s * s + root2 * w2 * s + w2 * w2)
    transition = (1 + s / w3) / (1 + s / (q4 * w4) + (s / w4) ** 2)
    step = ((1 + s / (q5 * w5) + (s / w5) ** 2) / (1 + s / (q6 * w6) + (s / w6) ** 2)
            * (w5 / w6) ** 2)
    return high_pass * low_pass * transition * step


def wk_gain(f) -> np.ndarray:
    """
    Magnitude ``|H(j 2 pi f)|`` of the Wk weighting (unitless) at frequencies ``f`` (Hz).

    Parameters
    ----------
    f : array_like
        Frequencies in Hz.

    Returns
    -------
    numpy.ndarray or float
        The gain, same shape as ``f`` (a float for a scalar ``f``). About 0.482 at 1 Hz,
        1.04 at 5-8 Hz, 0 at 0 Hz.

    """
    gain = np.abs(wk_response(f))
    return float(gain) if gain.ndim == 0 else gain


def _check_signal(signal, fs: float) -> np.ndarray:
    x = np.asarray(signal, dtype=float)
    if x.ndim == 0 or x.shape[-1] == 0:
        raise ValueError('the signal has no samples')
    check_sampling_rate(fs)
    return x


def check_sampling_rate(fs: float) -> None:
    """Refuse a sampling rate ``fs`` (Hz) that is not positive and finite (ValueError)."""
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f'the sampling rate must be positive and finite, got {fs!r} Hz')


def bin_spacing(n: int, fs: float) -> float:
    """Return the bins' spacing (Hz) as ``numpy.fft.rfftfreq(n, 1 / fs)`` computes it."""
    return 1.0 / (n * (1.0 / fs))


def wk_weighted(signal, fs: float) -> np.ndarray:
    """
    Return the signal filtered by Wk, applied in the frequency domain.

    Parameters
    ----------
    signal : array_like
        Equally spaced samples (e.g. body acceleration in m/s^2), along the last axis.
        The mean need not be zero: the weighting removes it (``H(0) = 0``).
    fs : float
        Sampling rate in Hz. Frequencies above ``fs / 2`` cannot be weighted; the 100 Hz
        band limit only takes effect for ``fs`` well above 200 Hz.

    Returns
    -------
    numpy.ndarray
        The weighted signal, same shape and unit as ``signal``. The record is treated as one
        period of a periodic signal (circular filtering).

    """
    x = _check_signal(signal, fs)
    n = x.shape[-1]
    spectrum = np.fft.rfft(x, axis=-1)
    # The bins' frequencies and responses a block at a time: the same values as
    # ``wk_response(np.fft.rfftfreq(n, 1 / fs))`` (element by element), without the
    # half-dozen complex temporaries of every bin at once (an hour at 1 kHz: 200 MB).
    spacing = bin_spacing(n, fs)
    bins = spectrum.shape[-1]
    for start in range(0, bins, RESPONSE_BLOCK):
        stop = min(bins, start + RESPONSE_BLOCK)
        spectrum[..., start:stop] *= wk_response(np.arange(start, stop, dtype=int) * spacing)
    return np.fft.irfft(spectrum, n, axis=-1)


def wk_rms(signal, fs: float):
    """
    Frequency-weighted rms ``a_w`` of ISO 2631-1 (eq. 1) with the Wk weighting.

    Parameters
    ----------
    signal : array_like
        Equally spaced acceleration samples in m/s^2, along the last axis.
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    float or numpy.ndarray
        The rms of :func:`wk_weighted` in m/s^2 (an array for a multi-dimensional input). A
        sine of amplitude ``A`` at ``f`` gives ``A / sqrt(2) * wk_gain(f)``.

    """
    if long_records.is_long(signal):
        check_sampling_rate(fs)
        return _long_wk_rms(signal, fs)
    y = wk_weighted(signal, fs)
    value = Running(('rms',), y.shape[:-1]).add(y).rms()
    return float(value) if value.ndim == 0 else value


def _long_wk_rms(samples, fs: float) -> float:
    """
    :func:`wk_rms` of a long 1-D record from its weighted bins, a block at a time.

    By Parseval's theorem ``sum y_j^2 = sum |Y_k|^2 / n`` over the ``n`` bins of the full
    spectrum, which is Hermitian: the bins ``1 .. (n - 1) // 2`` count twice, and bin 0 and
    (for an even ``n``) the Nyquist bin once, with only their real parts, as
    ``numpy.fft.irfft`` takes them.
    """
    n = len(samples)
    spacing = bin_spacing(n, fs)
    power = 0.0
    for first, bins in long_records.rfft_blocks(samples):
        index = np.arange(first, first + bins.size)
        weighted = bins * wk_response(index * spacing)
        squared = weighted.real ** 2 + weighted.imag ** 2
        once = (index == 0) | ((n % 2 == 0) & (index == n // 2))
        squared[once] = weighted.real[once] ** 2
        power += float(np.sum(squared) * 2.0 - np.sum(squared[once]))
    return math.sqrt(power / n) / math.sqrt(n)
