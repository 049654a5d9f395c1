"""
Arithmetic that reads the same on one float and on an ``(N,)`` batch of them.

Every law, sensor, road, score and vehicle model is written once, in plain arithmetic
(``+ - * /`` and comparisons work on floats and numpy arrays alike) and the few functions
below. A single run passes :data:`SCALAR`, whose functions are those of :mod:`math` and
the built-ins, so that it keeps the speed (and the exact rounding) of float code; a batch
passes :data:`ARRAY`, the numpy ufuncs. Measured on the quarter car's RK4 step: a batch of
one in numpy runs at 3 % of the float code's speed, which is why a single run is not a
batch of one (docs/architecture.md).

``where(c, a, b)`` evaluates both branches, as numpy does; ``any(c)`` and ``all(c)`` let
code skip an optional term when no member has it switched on.

``rint`` rounds to the nearest integer (halves to even, as :func:`numpy.rint`), ``ceil``
rounds up to an integer (an ``int``, an int64 array), ``largest`` is the largest member's
value, ``take(table, index)`` reads a 1-D table at an index or an array of them, and
``constant(value, like)`` is ``value`` in the shape of ``like``. :func:`per_member` packs
one value per member (a gain, a sensor's constant) for the arithmetic.
"""

from __future__ import annotations

import math
import operator
from types import SimpleNamespace
from typing import Sequence

import numpy as np


def _where(condition, when_true, when_false):
    return when_true if condition else when_false


def _clip(value, low, high):
    return min(max(value, low), high)


def _sign(value):
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


def _same(value):
    return value


def _rint(value):
    # numpy's rint: halves to even, the sign of a zero kept, NaN and inf unchanged.
    return math.copysign(round(value), value) if math.isfinite(value) else value


def _any_member(value) -> bool:
    # A flag every member shares is a plain bool: np.any on it costs more than the test.
    return bool(value.any()) if isinstance(value, np.ndarray) else bool(value)


def _all_members(value) -> bool:
    return bool(value.all()) if isinstance(value, np.ndarray) else bool(value)


#: The operations on plain floats (``math`` and built-ins): a single run.
SCALAR = SimpleNamespace(
    batch=False, tanh=math.tanh, exp=math.exp, sqrt=math.sqrt, abs=abs, where=_where,
    minimum=min, maximum=max, clip=_clip, sign=_sign, isfinite=math.isfinite, any=bool,
    all=bool, cos=math.cos, sin=math.sin, rint=_rint, ceil=math.ceil, largest=_same,
    take=lambda table, index: float(table[index]),
    constant=lambda value, like: value, logical_not=operator.not_)

#: The same operations on numpy arrays of shape ``(N,)``: a batch of N members.
ARRAY = SimpleNamespace(
    batch=True, tanh=np.tanh, exp=np.exp, sqrt=np.sqrt, abs=np.abs, where=np.where,
    minimum=np.minimum, maximum=np.maximum, clip=lambda v, lo, hi: np.minimum(
        np.maximum(v, lo), hi), sign=np.sign, isfinite=np.isfinite, any=_any_member,
    all=_all_members, cos=np.cos, sin=np.sin, rint=np.rint,
    ceil=lambda v: np.ceil(v).astype(np.int64), largest=np.max,
    take=lambda table, index: table[index],
    constant=lambda value, like: np.full(np.shape(like), value), logical_not=np.logical_not)


def ops_for(value) -> SimpleNamespace:
    """Return :data:`ARRAY` for a numpy array, else :data:`SCALAR`."""
    return ARRAY if isinstance(value, np.ndarray) else SCALAR


def shared_or_array(values: Sequence, dtype: type | None = float):
    """
    Return ``values[0]`` (as ``dtype``) if every value is equal, else the array of them.

    A batch's per-member value: broadcasting a float (or a bool) is cheaper than reading an
    array and gives the same products, and ``ops.any`` on a shared ``False`` skips a term.
    ``dtype=None`` keeps the values' own type.
    """
    convert = (lambda v: v) if dtype is None else dtype
    first = convert(values[0])
    # The members of a batch often share one object: the identity check is the cheap test.
    if all(v is values[0] for v in values) or all(convert(v) == first for v in values):
        return first
    return np.array(values, dtype=dtype)


def per_member(values: Sequence, ops: SimpleNamespace):
    """
    Return one value per member as the arithmetic takes it.

    With :data:`SCALAR` (one member) the value itself; with :data:`ARRAY`
    :func:`shared_or_array` of the values in their own type.
    """
    return shared_or_array(values, None) if ops.batch else values[0]
