"""
What a vehicle model declares.

One integrator, one contract and one set of tools serve every model.

A model is a class with class-level declarations and two functions of plain arithmetic
(see :mod:`suspension_msgs_py.arrayops`): the same code runs on one member (floats) and on
an ``(N,)`` batch (arrays). :func:`suspension_sim.models.integrate.rk4_step` integrates any
model; nothing else in the project may assume a number of states, wheels or actuators: it
reads them here.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, fields, is_dataclass, replace
from types import SimpleNamespace
from typing import Any, Sequence

from suspension_msgs_py.arrayops import shared_or_array


@dataclass(frozen=True)
class Track:
    """
    One road track: the line a wheel runs on.

    ``name`` names it in topics and bags (``'road'`` for the quarter car's one track,
    ``'front'``/``'rear'`` for the half car); ``offset_field`` names the model parameter
    (m) the track lies behind the first one, so that its wheel meets a road point
    ``offset / speed`` seconds later (empty: it is the first track).
    """

    name: str
    offset_field: str = ''


@dataclass(frozen=True)
class Corner:
    """
    One corner of a model seen as a quarter car: what a decentralised controller runs on.

    ``name`` names the corner in scores (``'front'``); ``prefix`` is the one of its channels
    (``'front_'``: ``front_deflection``; ``''`` for the quarter car, whose channels are the
    quarter car's). Corner ``i`` has actuator ``i`` and road track ``i``. ``mass_share`` is
    the fraction of the sprung mass the corner carries (the lever rule: ``b / L`` on the
    front of a half car, 1 for the quarter car); ``suspension`` holds the corner's
    ``unsprung_mass`` (kg), ``spring_linear`` (N/m), ``damping_extension`` and
    ``damping_compression`` (N s/m), ``tire_stiffness`` (N/m), ``tire_damping`` (N s/m),
    ``actuator_force_limit`` (N) and ``travel_limit`` (m).
    """

    name: str
    prefix: str
    mass_share: Any
    suspension: Any


class VehicleModel(abc.ABC):
    """
    A vehicle model: its states, actuators, road tracks and measured channels.

    Attributes
    ----------
    NAME : str
        The model's name in configs, bags and the command line (``quarter_car``).
    STATES : tuple of str
        The state components, SI units, in the order ``dynamics`` takes and returns them.
    ACTUATORS : tuple of str
        One force channel per actuator (N), in the order of ``u``.
    TRACKS : tuple of Track
        The road tracks, in the order of ``road``.
    CHANNELS : tuple of str
        The measured channels of :meth:`outputs`, in the order the state topic carries
        them (every channel but the time).
    CONFIG : str
        The model's parameter file in ``config/`` (``plant.yaml``).
    COMFORT_CHANNELS : tuple of str
        The body's accelerations the comfort scores weight (m/s^2, or rad/s^2 for a
        rotation).

    """

    NAME: str = ''
    STATES: tuple[str, ...] = ()
    ACTUATORS: tuple[str, ...] = ()
    TRACKS: tuple[Track, ...] = ()
    CHANNELS: tuple[str, ...] = ()
    CONFIG: str = ''
    COMFORT_CHANNELS: tuple[str, ...] = ()

    @staticmethod
    @abc.abstractmethod
    def dynamics(x: tuple, u: tuple, road: tuple, params, sprung_mass) -> tuple:
        """
        Return ``dx/dt`` for the state ``x`` under forces ``u`` and the road ``road``.

        ``road`` holds one ``(height, velocity)`` pair (m, m/s) per track; ``sprung_mass``
        (kg) is the load at this instant. Plain arithmetic: floats or ``(N,)`` arrays.
        """

    @staticmethod
    @abc.abstractmethod
    def outputs(x: tuple, u: tuple, road: tuple, params, sprung_mass) -> tuple:
        """Return the measured channels (:attr:`CHANNELS`, SI units) at the state ``x``."""

    @staticmethod
    @abc.abstractmethod
    def static_tire_loads(params, sprung_mass) -> tuple:
        """Return each tire's static load (N), one per track, at ``sprung_mass`` (kg)."""

    @staticmethod
    @abc.abstractmethod
    def corners(params) -> tuple[Corner, ...]:
        """Return each corner as a quarter car (:class:`Corner`), one per actuator, in order."""

    @staticmethod
    @abc.abstractmethod
    def actuator_settings(params) -> tuple:
        """
        Return each actuator's settings for :class:`~suspension_sim.models.actuator.Actuator`.

        One per actuator, in the order of :attr:`ACTUATORS`, for one member's ``params``.
        """

    @classmethod
    def rest(cls) -> tuple:
        """Return the state at static equilibrium: every component 0 (deviations from it)."""
        return (0.0,) * len(cls.STATES)

    @classmethod
    def track_offsets(cls, params) -> tuple[float, ...]:
        """Each track's distance (m) behind the first, read from ``params``."""
        return tuple(getattr(params, t.offset_field) if t.offset_field else 0.0
                     for t in cls.TRACKS)


def member_params(members: Sequence) -> SimpleNamespace:
    """
    Return the parameters of a batch's members as one object for a model's functions.

    Every number field of the members' parameter dataclass becomes a float where all
    members share it, else an ``(N,)`` array of one value per member; a bool field (an
    option) becomes a shared bool or a bool mask. Other fields (tables, bounds) are left out.
    """
    distinct = {id(m): m for m in members}      # members often share one parameter object
    out = {}
    for f in fields(members[0]):
        first = getattr(members[0], f.name)
        if not isinstance(first, (bool, int, float)):
            continue
        kind = bool if isinstance(first, bool) else float
        if len(distinct) == 1:
            out[f.name] = kind(first)
        else:
            out[f.name] = shared_or_array([getattr(m, f.name) for m in members], kind)
    return SimpleNamespace(**out)


def stack_members(members: Sequence) -> Any:
    """
    Return a batch's parameters as one object of the members' own dataclass.

    Every number field becomes a float where all members share it, else an ``(N,)`` array of
    one value per member, and a nested dataclass (a half car's corner) is stacked the same
    way, so that the model's functions and the dataclass's methods run on the batch. Other
    fields (tables, bounds) are the first member's.
    """
    first = members[0]
    values = {}
    for f in fields(first):
        value = getattr(first, f.name)
        column = [getattr(m, f.name) for m in members]
        if is_dataclass(value):
            values[f.name] = stack_members(column)
        elif isinstance(value, (bool, int, float)):
            values[f.name] = shared_or_array(column, type(value))
    return replace(first, **values)
