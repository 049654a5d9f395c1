"""
Long records in bounded memory: their samples on disk, their DFT a block of bins at a time.

The Wk-weighted rms and the spectrum are defined on the discrete Fourier transform of the
whole scoring window (:mod:`~suspension_sim.evaluation.weighting`). For a long window
``numpy.fft.rfft`` needs memory that depends on the length's factors: a length with a large
prime factor goes through Bluestein's algorithm on arrays of the next good size above
``2 n``, about 520 MB for a prime number of samples near 3.6 million (an hour at 1 kHz),
against 110 MB for 3,600,000. Here the same transform is computed in a fixed amount of
memory, whatever ``n`` and its factors:

- :class:`SampleFile` keeps a record's samples (float64) in an anonymous temporary file as
  they arrive and reads back any span of them (``numpy.fromfile``, so nothing of the file
  stays in the process's memory);
- :func:`rfft_blocks` yields ``numpy.fft.rfft(x)`` a block of ``block`` bins at a time
  (Bluestein's algorithm: ``X_k = conj(w_k) sum_n x_n conj(w_n) w_(k-n)`` with the chirp
  ``w_m = exp(i pi m^2 / n)``; the convolution done block against block, with FFTs of
  ``2 block`` points). Its values equal numpy's to about 1e-15 of the largest bin; the
  time grows as ``n^2 / block`` (about 100 block products for an hour at 1 kHz).

Records of at most :data:`LONG_RECORD` samples keep numpy's transform, so the scores of
shorter runs are those computed before this module existed, bit for bit.
"""

from __future__ import annotations

import math
import tempfile

import numpy as np

#: Samples (and bins) per block of :func:`rfft_blocks`: FFTs of 2**19 points, 8 MB each.
BLOCK = 1 << 18

#: Longest record whose transform numpy computes whole (2**20 samples: 17.5 min at 1 kHz);
#: its Bluestein arrays then stay under about 150 MB whatever the length's factors.
LONG_RECORD = 1 << 20

#: Longest record :func:`chirp` reduces exactly in int64 (``m^2`` for ``|m| < 1.5 n``).
MAX_SAMPLES = 1 << 31


class SampleFile:
    """
    A record of float64 samples on disk: appended in blocks, read back by spans.

    ``len()`` is the number of samples; ``samples[a:b]`` (steps of 1 only) is a view of
    that span, itself a :class:`SampleFile` sharing the file; :meth:`read` returns the
    values of a span as an array. :func:`numpy.asarray` reads the whole span.
    """

    def __init__(self, directory: str | None = None) -> None:
        self._file = tempfile.TemporaryFile(dir=directory)
        self._start, self._stop, self._base = 0, None, self

    @property
    def _size(self) -> int:
        return self._file.seek(0, 2) // 8

    def append(self, values) -> None:
        """Append ``values`` (float64) at the end of the record."""
        if self._base is not self:
            raise ValueError('a span of a sample file cannot be appended to')
        self._file.seek(0, 2)
        np.ascontiguousarray(values, dtype=float).tofile(self._file)

    def __len__(self) -> int:
        stop = self._size if self._stop is None else self._stop
        return max(0, stop - self._start)

    def __getitem__(self, span: slice) -> SampleFile:
        if not isinstance(span, slice) or span.step not in (None, 1):
            raise TypeError('a sample file is read by spans (a:b) only')
        start, stop, _ = span.indices(len(self))
        view = object.__new__(SampleFile)
        view._file, view._base = self._file, self._base
        view._start, view._stop = self._start + start, self._start + max(start, stop)
        return view

    def read(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Return the samples ``start:stop`` of this span (a new float64 array)."""
        start, stop, _ = slice(start, stop).indices(len(self))
        count = max(0, stop - start)
        self._file.seek(8 * (self._start + start))
        values = np.fromfile(self._file, dtype=float, count=count)
        if values.size != count:
            raise OSError(f'the sample file ended after {values.size} of {count} samples')
        return values

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        values = self.read()
        return values if dtype is None else values.astype(dtype)

    def close(self) -> None:
        """Delete the file (every span of it)."""
        self._file.close()


def is_long(signal) -> bool:
    """Whether ``signal`` is a 1-D record that :func:`rfft_blocks` should transform."""
    if isinstance(signal, SampleFile):
        return len(signal) > LONG_RECORD
    shape = np.shape(signal)
    return len(shape) == 1 and shape[0] > LONG_RECORD


def chirp(m, n: int) -> np.ndarray:
    """
    Bluestein's chirp ``exp(i pi m^2 / n)`` at the integers ``m``, reduced exactly.

    ``m^2`` is taken modulo ``2 n`` in int64 before the exponential (the chirp has period
    ``2 n`` in ``m^2``), so the phase stays below ``2 pi`` and is rounded once.
    """
    m = np.asarray(m, dtype=np.int64)
    return np.exp(1j * math.pi / n * ((m * m) % (2 * n)))


def _read(samples, start: int, stop: int) -> np.ndarray:
    if isinstance(samples, SampleFile):
        return samples.read(start, stop)
    return np.asarray(samples[start:stop], dtype=float)


def rfft_blocks(samples, block: int | None = None, bins: int | None = None):
    """
    Yield ``numpy.fft.rfft(samples)`` in blocks of bins, in a fixed amount of memory.

    Parameters
    ----------
    samples : numpy.ndarray or SampleFile
        The record, 1-D, ``n`` real samples (any unit; the bins are in that unit).
    block : int, optional
        Default :data:`BLOCK`. Bins per yielded block, and samples per block of the
        convolution. The memory is a few arrays of ``2 block`` complex128 (8 MB each for
        the default), and the time about ``n^2 / block^2`` products of two FFTs of
        ``2 block`` points.
    bins : int, optional
        Stop after this many bins (default all ``n // 2 + 1``): the spectrum up to 10 Hz
        needs only the first blocks.

    Yields
    ------
    (int, numpy.ndarray)
        The index of the block's first bin and the block's bins (complex).

    """
    n = len(samples)
    block = BLOCK if block is None else int(block)
    if not 0 < n < MAX_SAMPLES:
        raise ValueError(f'a record of {n} samples cannot be transformed in blocks '
                         f'(1 to {MAX_SAMPLES - 1})')
    total = n // 2 + 1 if bins is None else min(bins, n // 2 + 1)
    length = 2 * block
    offsets = np.arange(2 * block - 1, dtype=np.int64) - (block - 1)
    for first in range(0, total, block):
        accumulated = np.zeros(length, dtype=complex)
        for start in range(0, n, block):
            stop = min(n, start + block)
            weighted = _read(samples, start, stop) * np.conj(chirp(np.arange(start, stop), n))
            # The chirp w_(k - j) for k in this block of bins and j in this block of
            # samples: indices (first - start) - (block - 1) .. (first - start) + block - 1.
            segment = chirp(offsets + (first - start), n)
            accumulated += np.fft.fft(weighted, length) * np.fft.fft(segment, length)
            del weighted, segment
        last = min(total, first + block)
        # The circular convolution of length 2 block holds the linear one at block - 1 ..
        # 2 block - 2, where nothing wraps.
        convolved = np.fft.ifft(accumulated)[block - 1:block - 1 + last - first]
        yield first, np.conj(chirp(np.arange(first, last), n)) * convolved
