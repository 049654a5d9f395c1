"""
The car's sensors: what an accelerometer and a deflection sensor report of the true state.

Each channel turns the true signal ``x_k`` at sample ``k`` (period ``h``) into a reading::

    z_k = x_k + b + n_k                  bias b, white noise n_k ~ N(0, N^2 / (2 h))
    y_k = y_{k-1} + alpha (z_k - y_{k-1})   first-order low-pass, alpha = 1 - exp(-2 pi f_c h)
    q_k = clip(y_k, -range, range)       the full scale
    r_k = resolution * round(q_k / resolution)    quantisation (one LSB)
    output_k = r_{k - delay}             a pure delay of ``delay`` samples (0 before the start)

``N`` is the one-sided noise density (unit/sqrt(Hz)): white noise of variance ``N^2 / (2 h)``
has the one-sided power spectral density ``N^2`` up to the Nyquist frequency ``1 / (2 h)``.
Every stage is off at its default (0): a channel with every option off returns its input
unchanged, bit for bit, and draws no random numbers. The noise of each channel comes from its
own generator, seeded with ``(seed, channel index)``: a run is reproducible, and the graph's
sensors node and :func:`suspension_sim.evaluation.simulate.run` draw the same numbers.

The same classes serve a batch (:func:`suspension_sim.evaluation.batch.run_batch`): built
from one configuration per member, a channel's constants and state are ``(N,)`` arrays
and its arithmetic is that of one run (:mod:`suspension_msgs_py.arrayops`), so member ``i``
reads what the single run with its settings reads.

The configuration (``config/sensors/*.yaml``) is read by :func:`load_sensors`; the
accelerometers are given in the data sheet's units (ug/sqrt(Hz), mg, g), converted here.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import functools
import math
import os
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from suspension_msgs_py.arrayops import ARRAY, per_member, SCALAR
from suspension_msgs_py.config import config_dir, Fields, load_yaml

#: m/s^2 per g (standard gravity, ISO 80000-3), for the data sheets' units.
STANDARD_GRAVITY = 9.80665

#: The channels, in the order their generators are seeded.
CHANNELS = ('body_acceleration', 'deflection', 'wheel_acceleration')
#: The fields of a channel section (file units: see :data:`UNITS`), all 0 by default.
CHANNEL_FIELDS = ('noise_density', 'bias', 'bandwidth', 'range', 'resolution', 'delay')


@dataclass(frozen=True)
class ChannelSpec:
    """
    One sensor channel, SI units of its signal (m/s^2 or m).

    ``noise_density`` per sqrt(Hz) (one-sided), ``bias``, ``bandwidth`` (Hz, -3 dB of the
    first-order low-pass), ``full_scale`` (+/-), ``resolution`` (one LSB) and
    ``delay`` (samples); 0 switches a stage off.
    """

    noise_density: float = 0.0
    bias: float = 0.0
    bandwidth: float = 0.0
    full_scale: float = 0.0
    resolution: float = 0.0
    delay: int = 0

    @functools.cached_property
    def ideal(self) -> bool:
        # Cached: a batch asks every member's spec, most often one object shared by all.
        return self == ChannelSpec()


@dataclass(frozen=True)
class SensorConfig:
    """The sensor set: one :class:`ChannelSpec` per channel of :data:`CHANNELS`, a seed."""

    body_acceleration: ChannelSpec = field(default_factory=ChannelSpec)
    deflection: ChannelSpec = field(default_factory=ChannelSpec)
    wheel_acceleration: ChannelSpec = field(default_factory=ChannelSpec)
    seed: int = 0
    name: str = 'ideal'

    @functools.cached_property
    def ideal(self) -> bool:
        return all(getattr(self, c).ideal for c in CHANNELS)


def noise_std(density: float, step: float) -> float:
    """Return the std of white noise of one-sided density ``density`` sampled at ``step``."""
    return density / math.sqrt(2.0 * step)


#: Samples of noise drawn at once per generator: a block is the sequence of its single draws,
#: so a channel reads the same numbers whatever the block's length.
NOISE_BLOCK = 1024


class Noise:
    """
    Standard normal draws of every member's generator, one sample at a time.

    ``generators`` holds one generator per member (``None``: the member draws nothing and
    reads 0); ``ops`` is :data:`~suspension_msgs_py.arrayops.SCALAR` for one run (floats)
    or :data:`~suspension_msgs_py.arrayops.ARRAY` for a batch (``(N,)`` arrays).
    """

    def __init__(self, generators: Sequence[np.random.Generator | None], ops) -> None:
        self.generators = [(i, g) for i, g in enumerate(generators) if g is not None]
        self.size = len(generators)
        self.ops = ops
        self.rows: list | np.ndarray = []
        self.row = 0

    def draw(self):
        """Return this sample's draws (0 for a member without a generator)."""
        if self.row == len(self.rows):
            if self.ops.batch:
                # Refilled in place (the rows of members without a generator stay 0).
                if len(self.rows) != NOISE_BLOCK:
                    self.rows = np.zeros((NOISE_BLOCK, self.size))
                for i, generator in self.generators:
                    self.rows[:, i] = generator.standard_normal(NOISE_BLOCK)
            else:
                # A float list: indexing it is cheaper than reading numpy scalars.
                self.rows = self.generators[0][1].standard_normal(NOISE_BLOCK).tolist()
            self.row = 0
        self.row += 1
        return self.rows[self.row - 1]


class DelayLine:
    """A pure delay of ``delay`` samples (an int, or one per member), reading 0 at first."""

    def __init__(self, delay, size: int, ops) -> None:
        self.delay = delay
        self.length = int(ops.largest(delay)) + 1
        self.line = np.zeros((self.length, size)) if ops.batch else [0.0] * self.length
        # Each member reads its own row (a copy: the line's rows are written again).
        self.columns = np.arange(size) if ops.batch else None
        self.k = 0

    def push(self, value):
        """Store this sample's ``value``; return the one of ``delay`` samples ago."""
        self.line[self.k % self.length] = value
        rows = (self.k - self.delay) % self.length
        self.k += 1
        return self.line[rows] if self.columns is None else self.line[rows, self.columns]


class Channel:
    """
    One channel's state, of one run or of every member of a batch.

    Parameters
    ----------
    spec : ChannelSpec or sequence of ChannelSpec
        The channel, or one per member of a batch: then every constant and state is an
        ``(N,)`` array (or a float all members share) and :meth:`read` takes arrays.
    step : float
        The plant's sample period (s).
    seed : int or sequence of int
        The sensor set's seed (one per member for a batch).
    index : int
        The channel's index in :data:`CHANNELS`: its generator is seeded ``(seed, index)``,
        so member ``i`` of a batch draws the numbers of the single run with its settings.

    """

    def __init__(self, spec: ChannelSpec | Sequence[ChannelSpec], step: float,
                 seed: int | Sequence[int], index: int) -> None:
        batch = not isinstance(spec, ChannelSpec)
        specs = list(spec) if batch else [spec]
        seeds = list(seed) if batch else [seed]
        ops = self.ops = ARRAY if batch else SCALAR
        self.spec = spec
        ideal = [s.ideal for s in specs]
        self.ideal = all(ideal)
        # Members passed unchanged in a batch of some that are not.
        self.passed = per_member(ideal, ops) if any(ideal) and not self.ideal else None
        sigmas = [noise_std(s.noise_density, step) for s in specs]
        self.sigma = per_member(sigmas, ops)
        generators = [np.random.default_rng([s, index]) if sigma > 0.0 else None
                      for s, sigma in zip(seeds, sigmas)]
        self.noise = Noise(generators, ops) if any(g is not None for g in generators) else None
        self.bias = per_member([s.bias for s in specs], ops)
        self.alpha = per_member([1.0 - math.exp(-2.0 * math.pi * s.bandwidth * step)
                                 if s.bandwidth > 0.0 else 1.0 for s in specs], ops)
        scales = [s.full_scale for s in specs]
        self.full_scale = per_member(scales, ops)
        self.floor = per_member([-x for x in scales], ops)
        self.clipped = per_member([x > 0.0 for x in scales], ops)
        self.clip_some, self.clip_all = ops.any(self.clipped), ops.all(self.clipped)
        resolutions = [s.resolution for s in specs]
        self.resolution = per_member(resolutions, ops)
        # A member without quantisation divides by 1 and keeps its value: no 0 / 0.
        self.divisor = per_member([x if x > 0.0 else 1.0 for x in resolutions], ops)
        self.quantised = per_member([x > 0.0 for x in resolutions], ops)
        self.quantise_some = ops.any(self.quantised)
        self.quantise_all = ops.all(self.quantised)
        delays = [s.delay for s in specs]
        self.line = DelayLine(per_member(delays, ops), len(specs), ops) if any(delays) \
            else None
        self.filtered = None

    def read(self, value):
        """Return the reading for the true ``value`` at the next sample (one call a sample)."""
        if self.ideal:
            return value
        ops = self.ops
        z = value + self.bias
        if self.noise is not None:
            z += self.sigma * self.noise.draw()  # sigma is 0 where a member draws nothing
        # The filter starts at its first input: a sensor powered up before the run.
        self.filtered = z if self.filtered is None else \
            self.filtered + self.alpha * (z - self.filtered)
        y = self.filtered
        if self.clip_some:
            clipped = ops.clip(y, self.floor, self.full_scale)
            y = clipped if self.clip_all else ops.where(self.clipped, clipped, y)
        if self.quantise_some:
            quantised = self.resolution * ops.rint(y / self.divisor)
            y = quantised if self.quantise_all else ops.where(self.quantised, quantised, y)
        if self.line is not None:
            y = self.line.push(y)
        return y if self.passed is None else ops.where(self.passed, value, y)


def _field(sample, name: str):
    return sample[name] if isinstance(sample, Mapping) else getattr(sample, name)


class SensorSet:
    """
    Every channel of a :class:`SensorConfig` at the plant's sample period ``step`` (s).

    Given a sequence of configurations, the sensors of every member of a batch: the
    channels read ``(N,)`` arrays, member ``i`` as the set of ``config[i]`` alone would.
    A sample is any object with the channels' fields, or a mapping of them.
    """

    def __init__(self, config: SensorConfig | Sequence[SensorConfig], step: float) -> None:
        batch = not isinstance(config, SensorConfig)
        configs = list(config) if batch else [config]
        self.config = config
        self.ideal = all(c.ideal for c in configs)
        self.channels = {}
        for index, name in enumerate(CHANNELS):
            specs = [getattr(c, name) for c in configs]
            seeds = [c.seed for c in configs]
            self.channels[name] = Channel(specs if batch else specs[0], step,
                                          seeds if batch else seeds[0], index)

    def read(self, sample) -> dict:
        """
        Return the readings of one plant sample.

        Call once per sample, in order: each call advances the filters, delays and noise.
        """
        return {name: channel.read(_field(sample, name))
                for name, channel in self.channels.items()}

    def measured(self, sample):
        """
        Return ``sample`` with the measured channels replaced by the readings (a copy).

        With ideal sensors, ``sample`` itself.
        """
        if self.ideal:
            return sample
        if isinstance(sample, Mapping):
            return dict(sample, **self.read(sample))
        return replace(sample, **self.read(sample))


#: Per channel: the file's units of (range, bias and resolution, noise density) in SI.
#: Accelerometers as data sheets give them: g, mg, ug/sqrt(Hz); the deflection in m.
UNITS = {
    'body_acceleration': (STANDARD_GRAVITY, 1e-3 * STANDARD_GRAVITY, 1e-6 * STANDARD_GRAVITY),
    'wheel_acceleration': (STANDARD_GRAVITY, 1e-3 * STANDARD_GRAVITY, 1e-6 * STANDARD_GRAVITY),
    'deflection': (1.0, 1.0, 1.0),
}


def parse_channel(fields: Fields, units: tuple[float, float, float]) -> ChannelSpec:
    """Read one channel section, converted to SI with ``units`` (see :data:`UNITS`)."""
    range_unit, unit, noise_unit = units
    spec = ChannelSpec(
        noise_density=fields.number('noise_density', 0.0, nonnegative=True) * noise_unit,
        bias=fields.number('bias', 0.0) * unit,
        bandwidth=fields.number('bandwidth', 0.0, nonnegative=True, maximum=1.0e5),
        full_scale=fields.number('range', 0.0, nonnegative=True) * range_unit,
        resolution=fields.number('resolution', 0.0, nonnegative=True) * unit,
        delay=fields.integer('delay', 0, minimum=0, maximum=1000))
    fields.reject_unknown()
    return spec


def parse_sensors(fields: Fields, name: str = 'sensors') -> SensorConfig:
    """
    Build a :class:`SensorConfig` from a sensors file.

    Accelerometer sections take ``range`` in g, ``bias`` and ``resolution`` in mg,
    ``noise_density`` in ug/sqrt(Hz); the deflection section is in m and m/sqrt(Hz).
    """
    seed = fields.integer('seed', 0, minimum=0, maximum=2**63 - 1)
    specs = {channel: parse_channel(fields.section(channel, {}), UNITS[channel])
             for channel in CHANNELS}
    fields.reject_unknown()
    return SensorConfig(seed=seed, name=name, **specs)


def sensors_path(name_or_path: str | os.PathLike = 'ideal',
                 directory: str | os.PathLike | None = None) -> Path:
    """Return the file of sensor set ``name_or_path``: ``config/sensors/<name>.yaml``."""
    path = Path(name_or_path)
    if path.suffix not in ('.yaml', '.yml'):
        base = Path(directory) if directory is not None else config_dir()
        path = base / 'sensors' / f'{name_or_path}.yaml'
    return path


def load_sensors(name_or_path: str | os.PathLike = 'ideal',
                 directory: str | os.PathLike | None = None) -> SensorConfig:
    """Load ``config/sensors/<name>.yaml`` (or a path to a YAML file)."""
    path = sensors_path(name_or_path, directory)
    return parse_sensors(load_yaml(path), path.stem)


class SensorDriver:
    """
    What the sensors node does with each state: read it once, answer repeats the same.

    In lockstep the plant offers a sample again until it is answered; the sensors must not
    advance (noise, filters, delays) on a repeat, or the run would depend on timing.
    """

    def __init__(self, config: SensorConfig, step: float) -> None:
        self.sensors = SensorSet(config, step)
        self.last: tuple[int, object] | None = None
        self.repeats = 0

    def on_state(self, ns: int, sample):
        """Return the measured sample for the state stamped ``ns`` (ns)."""
        if self.last is not None and self.last[0] == ns:
            self.repeats += 1
            return self.last[1]
        measured = self.sensors.measured(sample)
        self.last = (ns, measured)
        return measured
