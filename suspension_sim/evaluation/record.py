"""
The one record of a closed-loop run, whatever produced it: simulate, the graph or a bag.

A :class:`RunRecord` holds the time base, the channels, what the run was (scenario,
controller, mass, scoring window, source), its scores and its counts. ``simulate`` returns
one, the graph supervisor builds one from the states it collected, ``load_run`` builds one
from a bag, and the report draws and tabulates them: nothing converts between record types.

Channels (SI units), one sample per plant step at ``t``:

- the state channels of the contract (:data:`suspension_msgs_py.topics.STATE_CHANNELS`):
  ``applied_force`` there is the force held over the step that *ended* at ``t``, as the
  state topic carries it;
- ``command`` (simulate only): the force the controller asked for at ``t`` (N);
- ``force`` (simulate only): the force the actuator applied over ``[t, t + step)`` after
  saturation (N), i.e. ``applied_force`` of the next sample.
- ``estimated_position``, ``estimated_velocity`` (simulate only): the control loop's
  complementary-filter estimates of x_c (m) and x_c' (m/s) after the sample at ``t``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from suspension_msgs_py.topics import STATE_CHANNELS
from suspension_sim.evaluation.scores import window_mask
from suspension_sim.models.registry import model_class

#: Channels every record has (the report and the scores need them).
REQUIRED_CHANNELS = ('body_acceleration', 'deflection', 'tire_load', 'road_height',
                     'sprung_mass')


@dataclass(eq=False)
class RunRecord:
    """
    One run: time, channels, what it was, its scores and counts.

    Compared by identity: its arrays make value equality ambiguous.

    Attributes
    ----------
    scenario : str
        Scenario name ('?' when a bag does not say).
    controller : str
        The controller's label: the law, with its switches (``'passive -> tdannc at 1.5 s'``).
    mass : str
        The sprung-mass schedule, as ``MassSchedule.describe`` writes it.
    t : numpy.ndarray
        Sample instants (s), increasing.
    channels : dict of str to numpy.ndarray
        Channel name -> values at ``t`` (see the module docstring).
    window : tuple of float
        The scoring window (s).
    source : str
        ``'simulate'``, ``'graph'`` or the bag's path.
    scores : dict of str to float
        Scores over ``window`` (empty until scored).
    counts : dict of str to int
        Run counts: ``saturated_steps``, ``rejected_steps``, ``controller_faults`` and, for
        recorded runs, ``expected_samples`` and ``missing_samples``.
    events : list of dict
        The run's events (``{'t', 'node', 'kind', 'level', **details}``), in order.
    diagnostics : list of dict
        The controller's diagnostics at every sample, when asked for (simulate).
    meta : dict
        Whatever else the producer knows (gains, switches, bag counts, exit codes).
    model : str
        The vehicle model run (``half_car``); empty for the quarter car of the contract,
        which needs :data:`REQUIRED_CHANNELS` only (a bag may lack others). Any other model's
        record has every channel of the model.

    """

    scenario: str
    controller: str
    mass: str
    t: np.ndarray
    channels: dict[str, np.ndarray]
    window: tuple[float, float]
    source: str = 'simulate'
    scores: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)
    diagnostics: list[dict[str, float]] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)
    model: str = ''

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        self.channels = {name: np.asarray(x, dtype=float) for name, x in self.channels.items()}
        required = model_class(self.model).CHANNELS if self.model else REQUIRED_CHANNELS
        missing = [name for name in required if name not in self.channels]
        if missing:
            raise ValueError(f'{self.name}: channels lack {", ".join(missing)}')
        wrong = [name for name, x in self.channels.items() if x.shape != self.t.shape]
        if self.t.ndim != 1 or wrong:
            raise ValueError(f'{self.name}: t and channels {", ".join(wrong)} differ in shape')
        self.window = (float(self.window[0]), float(self.window[1]))

    def __getitem__(self, channel: str) -> np.ndarray:
        """Return the values of ``channel`` at ``t``."""
        try:
            return self.channels[channel]
        except KeyError:
            raise KeyError(f'{self.name}: no channel {channel!r} (it has '
                           f'{", ".join(self.channels)})') from None

    @property
    def name(self) -> str:
        """``scenario / controller / mass``, as tables and figures label the run."""
        return f'{self.scenario} / {self.controller} / {self.mass}'

    @property
    def samples(self) -> int:
        return int(self.t.size)

    def window_mask(self, window: tuple[float, float] | None = None) -> np.ndarray:
        """Boolean mask of the samples inside ``window`` (default the scoring window)."""
        return window_mask(self.t, self.window if window is None else window)

    def state_channels(self) -> dict[str, np.ndarray]:
        """Return the contract's state channels this record has, in the contract's order."""
        return {name: self.channels[name] for name in STATE_CHANNELS if name in self.channels}
