"""
Road profiles: height ``x_g`` (m) and vertical velocity ``x_g'`` (m/s) at any sim time.

Every road is a callable ``road(t) -> (height, velocity)`` with ``t`` in seconds, plus
:meth:`Road.evaluate` for arrays. The tire damper needs the velocity, so both are given.
The roads below are written once for a time and for an array of times
(:mod:`suspension_msgs_py.arrayops`): a single run evaluates them one grid instant at a time
(:func:`road_on_grid`), a batch on its whole grid at once (:func:`road_table`), by the same
formulas.

- :class:`BumpRoad`: paper eq. 42, ``x_g = h (1 - cos(2 pi v t / L))`` on ``[0, L/v]``.
- :class:`SineRoad`: paper eq. 43, ``x_g = A sin(2 pi f t)``.
- :class:`IsoRandomRoad`: paper eq. 44 with its units corrected (docs/model.md), an ISO 8608
  class A-H road as filtered white noise, seeded and exactly discretised.
"""

from __future__ import annotations

from collections import OrderedDict
import math
from typing import Any, Mapping

import numpy as np
from suspension_msgs_py.arrayops import ops_for
from suspension_msgs_py.config import ConfigError, Fields

ISO_CLASSES = 'ABCDEFGH'
ISO_REFERENCE_FREQUENCY = 0.1  # n0, cycles/m (ISO 8608)
NOISE_CONVENTIONS = ('one_sided', 'two_sided')


def iso_class_gq(road_class: str) -> float:
    """
    Geometric-mean displacement PSD ``Gq(n0)`` of an ISO 8608 class, in m^3.

    A = 16e-6 m^3, and each class is four times the previous one up to H = 262144e-6 m^3.
    """
    if not isinstance(road_class, str) or road_class.upper() not in ISO_CLASSES:
        raise ValueError(f'unknown ISO 8608 road class {road_class!r} (A-H)')
    return 16e-6 * 4.0 ** ISO_CLASSES.index(road_class.upper())


class Road:
    """
    Base class: a road as a function of sim time.

    ``ARRAYS`` tells that ``road(t)`` also takes an array of times (the project's roads,
    written in :mod:`suspension_msgs_py.arrayops` arithmetic); any other road is evaluated
    one time at a time.
    """

    ARRAYS = False

    def __call__(self, t: float) -> tuple[float, float]:
        raise NotImplementedError

    def evaluate(self, times) -> tuple[np.ndarray, np.ndarray]:
        """Heights (m) and velocities (m/s) at an array of times (s), by the same formulas."""
        times = np.asarray(times, dtype=float).ravel()
        if self.ARRAYS:
            return self(times)
        pairs = [self(float(t)) for t in times]
        out = np.array(pairs, dtype=float).reshape(-1, 2)
        return out[:, 0], out[:, 1]


class ZeroRoad(Road):
    """A flat road: the plant stays at rest."""

    ARRAYS = True

    def __call__(self, t):
        ops = ops_for(t)
        return ops.constant(0.0, t), ops.constant(0.0, t)


class BumpRoad(Road):
    """
    A single cosine bump (paper eq. 42).

    Parameters
    ----------
    half_height : float
        h (m); the bump is ``2 h`` high.
    length : float
        L, the bump length (m).
    speed : float
        v, the vehicle speed (m/s); the bump lasts ``L / v`` s.
    start : float
        Sim time at which the tire reaches the bump (s).

    """

    ARRAYS = True

    def __init__(self, half_height: float, length: float, speed: float,
                 start: float = 0.0) -> None:
        self.half_height = half_height
        self.length = length
        self.speed = speed
        self.start = start
        self.duration = length / speed
        self._omega = 2.0 * math.pi * speed / length

    def __call__(self, t):
        ops = ops_for(t)
        tau = t - self.start
        outside = (tau < 0.0) | (tau > self.duration)
        if ops.all(outside):
            return ops.constant(0.0, t), ops.constant(0.0, t)
        phase = self._omega * tau
        return (ops.where(outside, 0.0, self.half_height * (1.0 - ops.cos(phase))),
                ops.where(outside, 0.0, self.half_height * self._omega * ops.sin(phase)))


class SineRoad(Road):
    """A sinusoidal road ``x_g = A sin(2 pi f t)`` (paper eq. 43: A = 0.006 m, f = 1 Hz)."""

    ARRAYS = True

    def __init__(self, amplitude: float, frequency: float) -> None:
        self.amplitude = amplitude
        self.frequency = frequency
        self._omega = 2.0 * math.pi * frequency

    def __call__(self, t):
        ops = ops_for(t)
        phase = self._omega * t
        return (self.amplitude * ops.sin(phase),
                self.amplitude * self._omega * ops.cos(phase))


class IsoRandomRoad(Road):
    """
    ISO 8608 random road as first-order filtered white noise (paper eq. 44, corrected).

    ``x_g' = -2 pi n00 v x_g + 2 pi n0 sqrt(Gq(n0) v) w(t)``. The process is discretised
    exactly on a grid of spacing ``sample_interval`` (an AR(1) recursion, exact for any
    spacing), starting from ``x_g(0) = 0``, and interpolated linearly between grid points;
    the velocity is the slope of the grid segment (left-continuous at grid points), so a
    plant step inside one segment sees a consistent height and velocity.

    The noise intensity follows ``noise_convention``:

    - ``one_sided`` (default): ``w`` has a one-sided PSD of 1, so the one-sided displacement
      PSD is ``Gq(n0) (n0 / n)^2`` above ``n00``: ISO 8608's definition.
    - ``two_sided``: ``w`` has a two-sided PSD of 1 (Euler-Maruyama increment
      ``b sqrt(dt) N(0, 1)``); the spectrum is then twice ISO 8608's, i.e. 3 dB above.

    Parameters
    ----------
    gq : float
        Gq(n0), displacement PSD at n0 (m^3).
    speed : float
        v (m/s).
    seed : int
        Seed of the noise; the same seed gives the same road.
    n0, n00 : float
        Reference and cut-off spatial frequencies (cycles/m).
    sample_interval : float
        Grid spacing in time (s).
    noise_convention : str
        ``one_sided`` or ``two_sided``.

    """

    BLOCK = 4096  # normals drawn per block: the road does not depend on how it is queried
    #: Blocks kept in memory, the most recently used (2 MB): a road of any length takes a
    #: fixed memory, plus one checkpoint a block (a few hundred bytes per 4096 points).
    KEPT = 64
    ARRAYS = True

    def __init__(self, gq: float, speed: float, seed: int = 1,
                 n0: float = ISO_REFERENCE_FREQUENCY, n00: float = 0.011,
                 sample_interval: float = 0.001, noise_convention: str = 'one_sided') -> None:
        if noise_convention not in NOISE_CONVENTIONS:
            raise ValueError(f'noise_convention must be one of {NOISE_CONVENTIONS}')
        self.gq, self.speed, self.seed = gq, speed, seed
        self.n0, self.n00 = n0, n00
        self.sample_interval = sample_interval
        self.noise_convention = noise_convention
        self.pole = 2.0 * math.pi * n00 * speed                # a, 1/s
        self.gain = 2.0 * math.pi * n0 * math.sqrt(gq * speed)  # b, m/s^0.5
        intensity = self.gain ** 2 * (0.5 if noise_convention == 'one_sided' else 1.0)
        self._phi = math.exp(-self.pole * sample_interval)
        self._sigma = math.sqrt(intensity * (1.0 - self._phi ** 2) / (2.0 * self.pole))
        self._rng = np.random.default_rng(seed)
        # Grid point 0 is x_g(0) = 0; point 1 + b BLOCK + i is value i of block b. Block b
        # starts from the height before it and the generator's state before its draws
        # (its checkpoint), so any block can be drawn again, exactly as the first time.
        self._checkpoints = [(0.0, self._rng.bit_generator.state)]
        self._blocks: OrderedDict[int, np.ndarray] = OrderedDict()

    def target_psd(self, n) -> np.ndarray:
        """
        One-sided spatial displacement PSD (m^3) the road is built to have at ``n`` (1/m).

        ``Gq(n0) n0^2 / (n^2 + n00^2)``, which is ISO 8608's ``Gq(n0) (n0/n)^2`` for n >> n00.
        """
        n = np.asarray(n, dtype=float)
        scale = 1.0 if self.noise_convention == 'one_sided' else 2.0
        return scale * self.gq * self.n0 ** 2 / (n ** 2 + self.n00 ** 2)

    def _draw(self, block: int) -> np.ndarray:
        """Return block ``block`` of the grid, drawn from its checkpoint (the one before)."""
        x, state = self._checkpoints[block]
        self._rng.bit_generator.state = state
        noise = self._sigma * self._rng.standard_normal(self.BLOCK)
        values = np.empty(self.BLOCK)
        phi = self._phi
        for i, e in enumerate(noise.tolist()):
            x = phi * x + e
            values[i] = x
        if block + 1 == len(self._checkpoints):
            self._checkpoints.append((x, self._rng.bit_generator.state))
        return values

    def _block(self, block: int) -> np.ndarray:
        """Return block ``block``, kept among the :attr:`KEPT` most recently used."""
        values = self._blocks.get(block)
        if values is not None:
            self._blocks.move_to_end(block)
            return values
        for earlier in range(len(self._checkpoints) - 1, block):
            self._remember(earlier, self._draw(earlier))    # each block's checkpoint once
        values = self._draw(block)
        self._remember(block, values)
        return values

    def _remember(self, block: int, values: np.ndarray) -> None:
        self._blocks[block] = values
        self._blocks.move_to_end(block)
        while len(self._blocks) > self.KEPT:
            self._blocks.popitem(last=False)

    def _span(self, first: int, last: int) -> np.ndarray:
        """Return the grid's points ``first .. last`` (m), a new array."""
        out = np.empty(last - first + 1)
        start = first
        if start == 0:
            out[0] = 0.0
            start = 1
        while start <= last:
            block, offset = divmod(start - 1, self.BLOCK)
            count = min(self.BLOCK - offset, last - start + 1)
            out[start - first:start - first + count] = \
                self._block(block)[offset:offset + count]
            start += count
        return out

    def _point(self, index: int) -> float:
        """Return grid point ``index`` (m)."""
        if index == 0:
            return 0.0
        block, offset = divmod(index - 1, self.BLOCK)
        return float(self._block(block)[offset])

    def grid(self, duration: float) -> np.ndarray:
        """Road heights at the grid points covering ``[0, duration]`` (m)."""
        last = int(math.ceil(duration / self.sample_interval - 1e-9))
        return self._span(0, last)

    def __call__(self, t):
        ops = ops_for(t)
        t = ops.where(t <= 0.0, 0.0, t)
        position = t / self.sample_interval
        segment = ops.maximum(ops.ceil(position - 1e-9) - 1, 0)
        if ops.batch:
            first = int(segment.min()) if segment.size else 0
            span = self._span(first, int(ops.largest(segment)) + 1 if segment.size else 1)
            x0, x1 = span[segment - first], span[segment + 1 - first]
        else:
            x0, x1 = self._point(segment), self._point(segment + 1)
        slope = (x1 - x0) / self.sample_interval
        return x0 + slope * (t - segment * self.sample_interval), slope


def grid_times(count: int, interval: float) -> np.ndarray:
    """``i * interval`` (s) for ``i = 0 .. count - 1``, the instants of :func:`road_on_grid`."""
    return np.arange(count, dtype=float) * interval


def road_table(road: Road, count: int, interval: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Heights (m) and velocities (m/s) of ``road`` at ``i * interval``, shape ``(count,)``.

    The whole road grid of a batch at once (``interval``:
    :func:`~suspension_msgs_py.timebase.grid_interval`), by the road's own formulas at the
    instants a single run evaluates them one at a time (:func:`road_on_grid`).
    """
    return road.evaluate(grid_times(count, interval))


def road_on_grid(road: Road, first_index: int, count: int,
                 interval: float) -> tuple[list[float], list[float]]:
    """
    Road at grid instants ``i * interval`` for ``i = first_index .. first_index+count-1``.

    The plant's runners and the road node all evaluate the road through this function, at
    the same floating-point instants (see :func:`suspension_sim.plant.step_grid`).
    """
    samples = [road(i * interval) for i in range(first_index, first_index + count)]
    return [s[0] for s in samples], [s[1] for s in samples]


ROAD_KINDS = ('zero', 'bump', 'sine', 'iso8608')


def parse_road(fields: Fields) -> Road:
    """Build a road from a scenario's ``road`` mapping (refusing bad values)."""
    kind = fields.string('kind', choices=ROAD_KINDS)
    scale = fields.number('scale', 1.0, nonnegative=True)
    if kind == 'zero':
        road: Road = ZeroRoad()
    elif kind == 'bump':
        road = BumpRoad(scale * fields.number('half_height', nonnegative=True),
                        fields.number('length', positive=True),
                        fields.number('speed', positive=True),
                        fields.number('start', 0.0, nonnegative=True))
    elif kind == 'sine':
        road = SineRoad(scale * fields.number('amplitude', nonnegative=True),
                        fields.number('frequency', positive=True))
    else:
        road_class = fields.raw('class', None)
        if road_class is not None and fields.has('gq'):
            raise fields.fail('gq', 'give either class or gq, not both', fields.raw('gq'))
        if road_class is not None:
            if not isinstance(road_class, str) or road_class.upper() not in ISO_CLASSES:
                raise fields.fail('class', 'unknown ISO 8608 road class (A-H)', road_class)
            gq = iso_class_gq(road_class)
        else:
            gq = fields.number('gq', positive=True)
        seed = fields.integer('seed', 1, minimum=0)
        road = IsoRandomRoad(
            gq * scale ** 2, fields.number('speed', positive=True), seed,
            fields.number('n0', ISO_REFERENCE_FREQUENCY, positive=True),
            fields.number('n00', 0.011, positive=True),
            fields.number('sample_interval', 0.001, positive=True, maximum=0.1),
            fields.string('noise_convention', 'one_sided', choices=NOISE_CONVENTIONS))
    fields.reject_unknown()
    return road


def road_from_spec(spec: Mapping[str, Any], source: str = 'road', **changes: Any) -> Road:
    """
    Return a road from a scenario's road mapping with ``changes`` applied (validated).

    For instance ``road_from_spec(scenario.road_spec, seed=7)`` is the scenario's random
    road with another seed; ``class`` may be given as ``road_class``.
    """
    data = dict(spec)
    if 'road_class' in changes:
        data.pop('gq', None)
        data['class'] = changes.pop('road_class')
    data.update(changes)
    return parse_road(Fields(data, source, 'road'))


__all__ = ['BumpRoad', 'ConfigError', 'IsoRandomRoad', 'Road', 'SineRoad', 'ZeroRoad',
           'iso_class_gq', 'parse_road', 'road_from_spec', 'road_table']
