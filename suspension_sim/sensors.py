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

The configuration (``config/sensors/*.yaml``) is read by :func:`load_sensors`; the
accelerometers are given in the data sheet's units (ug/sqrt(Hz), mg, g), converted here.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
import os
from pathlib import Path

import numpy as np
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

    @property
    def ideal(self) -> bool:
        return self == ChannelSpec()


@dataclass(frozen=True)
class SensorConfig:
    """The sensor set: one :class:`ChannelSpec` per channel of :data:`CHANNELS`, a seed."""

    body_acceleration: ChannelSpec = field(default_factory=ChannelSpec)
    deflection: ChannelSpec = field(default_factory=ChannelSpec)
    wheel_acceleration: ChannelSpec = field(default_factory=ChannelSpec)
    seed: int = 0
    name: str = 'ideal'

    @property
    def ideal(self) -> bool:
        return all(getattr(self, c).ideal for c in CHANNELS)


def noise_std(density: float, step: float) -> float:
    """Return the std of white noise of one-sided density ``density`` sampled at ``step``."""
    return density / math.sqrt(2.0 * step)


def quantise(value, resolution: float):
    """Round ``value`` to a multiple of ``resolution`` (0: unchanged); arrays too."""
    if resolution <= 0.0:
        return value
    return resolution * np.round(value / resolution)


class Channel:
    """One channel's state: its generator, low-pass output and delay line."""

    def __init__(self, spec: ChannelSpec, step: float, seed: int, index: int) -> None:
        self.spec = spec
        self.sigma = noise_std(spec.noise_density, step)
        self.rng = np.random.default_rng([seed, index]) if self.sigma > 0.0 else None
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * spec.bandwidth * step) \
            if spec.bandwidth > 0.0 else 1.0
        self.filtered: float | None = None
        self.line = [0.0] * spec.delay

    def read(self, value: float) -> float:
        """Return the reading for the true ``value`` at the next sample."""
        spec = self.spec
        if spec.ideal:
            return value
        z = value + spec.bias
        if self.rng is not None:
            z += self.sigma * float(self.rng.standard_normal())
        # The filter starts at its first input: a sensor powered up before the run.
        self.filtered = z if self.filtered is None else \
            self.filtered + self.alpha * (z - self.filtered)
        y = self.filtered
        if spec.full_scale > 0.0:
            y = min(max(y, -spec.full_scale), spec.full_scale)
        y = float(quantise(y, spec.resolution))
        if self.line:
            self.line.append(y)
            y = self.line.pop(0)
        return y


class SensorSet:
    """Every channel of a :class:`SensorConfig` at the plant's sample period ``step`` (s)."""

    def __init__(self, config: SensorConfig, step: float) -> None:
        self.config = config
        self.ideal = config.ideal
        self.channels = {name: Channel(getattr(config, name), step, config.seed, index)
                         for index, name in enumerate(CHANNELS)}

    def read(self, sample) -> dict[str, float]:
        """
        Return the readings of one plant sample (any object with the channels' fields).

        Call once per sample, in order: each call advances the filters, delays and noise.
        """
        return {name: channel.read(getattr(sample, name))
                for name, channel in self.channels.items()}

    def measured(self, sample):
        """
        Return ``sample`` with the measured channels replaced by the readings (a copy).

        With ideal sensors, ``sample`` itself.
        """
        if self.ideal:
            return sample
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
