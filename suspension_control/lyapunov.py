"""
The continuous Lyapunov equation of the TDANNC design (paper eq. 34), in plain numpy.

``Psi^T P + P Psi = -Gamma`` is linear in ``P``. With column-major stacking ``vec`` and
``vec(A X B) = (B^T kron A) vec(X)`` it becomes::

    (I kron Psi^T + Psi^T kron I) vec(P) = -vec(Gamma)

an ``n^2 x n^2`` linear system, solved directly: fine for the 2 x 2 error dynamics of the
paper (and any small ``n``). The system is singular exactly when two eigenvalues of ``Psi``
sum to zero, which a Hurwitz ``Psi`` never has.
"""

from __future__ import annotations

import numpy as np


class LyapunovError(ValueError):
    """The Lyapunov equation has no unique solution, or its input is malformed."""


def _square(name: str, matrix) -> np.ndarray:
    array = np.asarray(matrix, dtype=float)
    if array.ndim != 2 or array.shape[0] != array.shape[1] or array.shape[0] == 0:
        raise LyapunovError(f'{name} must be a non-empty square matrix (got shape '
                            f'{array.shape})')
    if not np.all(np.isfinite(array)):
        raise LyapunovError(f'{name} must be finite (got {array.tolist()})')
    return array


def solve_lyapunov(psi, gamma) -> np.ndarray:
    """
    Solve ``Psi^T P + P Psi = -Gamma`` for ``P`` (paper eq. 34).

    Parameters
    ----------
    psi : array_like, shape (n, n)
        The system matrix ``Psi`` (for the paper ``[[0, 1], [-Lambda_p, -Lambda_d]]``).
    gamma : array_like, shape (n, n)
        The right-hand side ``Gamma``. When it is symmetric, so is ``P``.

    Returns
    -------
    numpy.ndarray, shape (n, n)
        The unique solution ``P``. It is not checked for definiteness: see
        :func:`is_symmetric_positive_definite`.

    Raises
    ------
    LyapunovError
        When the shapes disagree, an entry is not finite, or the equation has no unique
        solution (two eigenvalues of ``Psi`` sum to zero).

    """
    psi = _square('Psi', psi)
    gamma = _square('Gamma', gamma)
    n = psi.shape[0]
    if gamma.shape != psi.shape:
        raise LyapunovError(f'Gamma must have the shape of Psi {psi.shape} '
                            f'(got {gamma.shape})')
    eye = np.eye(n)
    operator = np.kron(eye, psi.T) + np.kron(psi.T, eye)
    rhs = -gamma.reshape(-1, order='F')
    # Singular exactly when lambda_i + lambda_j = 0 for two eigenvalues of Psi.
    eig = np.linalg.eigvals(psi)
    sums = np.abs(eig[:, None] + eig[None, :])
    scale = max(1.0, float(np.max(np.abs(eig))))
    if float(np.min(sums)) <= 1e-10 * scale:
        raise LyapunovError('Psi^T P + P Psi = -Gamma has no unique solution: two '
                            'eigenvalues of Psi sum to zero (eigenvalues '
                            f'{", ".join(f"{v:.6g}" for v in eig)})')
    try:
        solution = np.linalg.solve(operator, rhs)
    except np.linalg.LinAlgError as exc:
        raise LyapunovError(f'Psi^T P + P Psi = -Gamma could not be solved ({exc})') from None
    return solution.reshape((n, n), order='F')


def lyapunov_residual(psi, gamma, p) -> float:
    """Largest absolute entry of ``Psi^T P + P Psi + Gamma`` (0 for an exact solution)."""
    psi = np.asarray(psi, dtype=float)
    p = np.asarray(p, dtype=float)
    return float(np.max(np.abs(psi.T @ p + p @ psi + np.asarray(gamma, dtype=float))))


def is_symmetric_positive_definite(matrix, rtol: float = 1e-10) -> bool:
    """
    Return True when ``matrix`` is symmetric (to ``rtol`` of its size) and positive definite.

    Definiteness is decided by a Cholesky factorisation of the symmetric part, which
    succeeds exactly for positive-definite matrices.
    """
    array = np.asarray(matrix, dtype=float)
    if array.ndim != 2 or array.shape[0] != array.shape[1] or array.size == 0:
        return False
    if not np.all(np.isfinite(array)):
        return False
    scale = max(float(np.max(np.abs(array))), np.finfo(float).tiny)
    if np.max(np.abs(array - array.T)) > rtol * scale:
        return False
    try:
        np.linalg.cholesky(0.5 * (array + array.T))
    except np.linalg.LinAlgError:
        return False
    return True


def definiteness_problem(matrix, rtol: float = 1e-10) -> str:
    """Why ``matrix`` is not symmetric positive definite, or ``''`` when it is."""
    array = np.asarray(matrix, dtype=float)
    if is_symmetric_positive_definite(array, rtol):
        return ''
    if array.ndim != 2 or array.shape[0] != array.shape[1] or array.size == 0:
        return f'not a square matrix (shape {array.shape})'
    if not np.all(np.isfinite(array)):
        return 'has non-finite entries'
    scale = max(float(np.max(np.abs(array))), np.finfo(float).tiny)
    if np.max(np.abs(array - array.T)) > rtol * scale:
        return 'not symmetric'
    eig = np.linalg.eigvalsh(0.5 * (array + array.T))
    return f'not positive definite (eigenvalues {", ".join(f"{v:.6g}" for v in eig)})'


def error_dynamics(lp: float, ld: float) -> tuple[np.ndarray, np.ndarray]:
    """``Psi`` and ``B`` of paper eq. 31 for ``e'' + Lambda_d e' + Lambda_p e = input``."""
    psi = np.array([[0.0, 1.0], [-float(lp), -float(ld)]])
    b = np.array([0.0, 1.0])
    return psi, b
