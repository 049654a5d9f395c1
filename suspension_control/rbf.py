"""
Gaussian radial-basis-function hidden layer (paper eq. 25).

Node ``j`` has centre ``c_j`` (one value per input dimension) and the common width ``b``::

    h_j(z) = exp(-||z - c_j||^2 / (2 b^2))

The paper gives its centres as ``[-2, -1, 0, 1, 2]`` for a two-dimensional input: node ``j``
sits at ``(c_j, c_j)``, the same value in every input dimension (:meth:`GaussianRBF.diagonal`).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np


class GaussianRBF:
    """
    A Gaussian RBF layer ``h(z)``, one output per node, each in ``(0, 1]``.

    Parameters
    ----------
    centres : array_like, shape (nodes, dimension)
        Centre of every node, in the units of the input ``z``.
    width : float
        The common width ``b`` (> 0), in the units of ``z``.

    """

    def __init__(self, centres, width: float) -> None:
        centres = np.asarray(centres, dtype=float)
        if centres.ndim != 2 or centres.shape[0] == 0 or centres.shape[1] == 0:
            raise ValueError(f'centres must be a (nodes, dimension) array (got shape '
                             f'{centres.shape})')
        if not np.all(np.isfinite(centres)):
            raise ValueError('centres must be finite')
        width = float(width)
        if not (math.isfinite(width) and width > 0.0):
            raise ValueError(f'width must be a positive number (got {width!r})')
        self.centres = centres
        self.width = width
        self._scale = -0.5 / (width * width)
        # Plain-float copy for the per-sample evaluation (faster than numpy for a few nodes).
        self._rows = [tuple(float(v) for v in row) for row in centres]

    @classmethod
    def diagonal(cls, centres: Sequence[float], width: float, dimension: int) -> 'GaussianRBF':
        """Nodes at ``(c_j, ..., c_j)``: each scalar centre repeated in every dimension."""
        if dimension < 1:
            raise ValueError(f'dimension must be at least 1 (got {dimension})')
        values = np.asarray(centres, dtype=float).reshape(-1)
        return cls(np.repeat(values[:, None], dimension, axis=1), width)

    @property
    def nodes(self) -> int:
        return self.centres.shape[0]

    @property
    def dimension(self) -> int:
        return self.centres.shape[1]

    def __call__(self, z) -> np.ndarray:
        """Return the node outputs ``h(z)``, shape ``(nodes,)``."""
        return np.array(self.evaluate(z))

    def evaluate(self, z: Sequence[float]) -> list[float]:
        """
        ``h(z)`` as a list of floats (the allocation-light form the controllers use).

        A non-finite input gives non-finite or zero outputs; callers check before use.
        """
        if len(z) != self.dimension:
            raise ValueError(f'input must have {self.dimension} elements (got {len(z)})')
        out = []
        for row in self._rows:
            distance = 0.0
            for zi, ci in zip(z, row):
                d = zi - ci
                distance += d * d
            out.append(math.exp(self._scale * distance))
        return out


class AdaptiveRBF:
    """
    RBF weights ``W`` adapted online by ``dW/dt = rate * s * h(z)`` (paper eq. 29).

    ``s`` is the scalar ``E^T P B`` of the caller; ``rate`` is ``+xi`` for the
    Lyapunov-consistent law, ``-xi`` for eq. 29 as printed. The integration is
    forward Euler over the sample period. :meth:`propose` computes the next weights without
    storing them, so a caller can refuse a non-finite step and keep its state intact.

    With ``limit > 0`` every step is followed by the projection onto the ball
    ``|W| <= limit`` (a standard robustness modification of adaptive laws, e.g. Ioannou &
    Sun, *Robust Adaptive Control*, section 8.5: inside the ball the law is unchanged, and
    when the ideal weights lie inside it the Lyapunov argument still holds). It bounds the
    parameter drift a persistent approximation error causes. ``limit = 0`` disables it.

    Parameters
    ----------
    layer : GaussianRBF
        The hidden layer ``h(z)``.
    rate : float
        The signed adaptation rate (1/s per unit of ``s`` and ``h``).
    limit : float
        Bound on ``|W|`` (units of ``W``), or 0 for none.

    """

    def __init__(self, layer: GaussianRBF, rate: float, limit: float = 0.0) -> None:
        if not (math.isfinite(limit) and limit >= 0.0):
            raise ValueError(f'limit must be a non-negative number (got {limit!r})')
        self.layer = layer
        self.rate = float(rate)
        self.limit = float(limit)
        self.weights = [0.0] * layer.nodes
        self.projected = False

    def reset(self) -> None:
        """``W = 0`` (paper section 4: the initial weights are zero)."""
        self.weights = [0.0] * self.layer.nodes
        self.projected = False

    def output(self, h: Sequence[float]) -> float:
        """``W^T h``."""
        return math.fsum(w * hj for w, hj in zip(self.weights, h))

    def propose(self, h: Sequence[float], s: float, dt: float) -> list[float]:
        """Return the weights one forward-Euler step of ``dt`` (s) later, projected; not stored."""
        gain = self.rate * s * dt
        weights = [w + gain * hj for w, hj in zip(self.weights, h)]
        if self.limit > 0.0:
            norm = math.sqrt(math.fsum(w * w for w in weights))
            if norm > self.limit:
                scale = self.limit / norm
                weights = [w * scale for w in weights]
        return weights

    def commit(self, weights: Sequence[float]) -> None:
        """Store weights from :meth:`propose`."""
        self.weights = list(weights)
        # On the boundary after a projection (up to rounding).
        self.projected = self.limit > 0.0 and self.norm() >= self.limit * (1.0 - 1e-12)

    def norm(self) -> float:
        """``|W|``, the Euclidean norm of the weights."""
        return math.sqrt(math.fsum(w * w for w in self.weights))
