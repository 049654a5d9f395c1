"""The Lyapunov solver (paper eq. 34) and the Gaussian RBF layer (eq. 25)."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
from scipy.linalg import solve_continuous_lyapunov
from suspension_control.lyapunov import (definiteness_problem, error_dynamics,
                                         is_symmetric_positive_definite, lyapunov_residual,
                                         LyapunovError, solve_lyapunov)
from suspension_control.rbf import AdaptiveRBF, GaussianRBF

LP, LD = 10.1409, 8.1413  # paper


def test_default_gamma_gives_spd_p_satisfying_eq34():
    psi, b = error_dynamics(LP, LD)
    gamma = np.diag([100.0, 100.0])
    p = solve_lyapunov(psi, gamma)
    assert_allclose(psi.T @ p + p @ psi, -gamma, rtol=0, atol=1e-12 * 100)
    assert lyapunov_residual(psi, gamma, p) < 1e-10
    assert_allclose(p, p.T, rtol=0, atol=1e-12)
    assert is_symmetric_positive_definite(p)
    assert np.all(np.linalg.eigvalsh(p) > 0)
    # Closed form for the 2x2 case: p12 = g/(2 Lp), p22 = (p12 + g/2)/Ld, p11 = Ld p12 + Lp p22.
    p12 = 100.0 / (2 * LP)
    p22 = (p12 + 50.0) / LD
    assert_allclose(p, [[LD * p12 + LP * p22, p12], [p12, p22]], rtol=1e-12)
    assert_allclose(p @ b, [p12, p22], rtol=1e-12)


def test_printed_gamma_is_indefinite_and_gives_pb_zero():
    psi, b = error_dynamics(LP, LD)
    gamma = np.array([[0.0, 1000.0], [1000.0, 0.0]])
    p = solve_lyapunov(psi, gamma)
    assert lyapunov_residual(psi, gamma, p) < 1e-9
    assert_allclose(p, [[-1000.0, 0.0], [0.0, 0.0]], atol=1e-9)
    assert_allclose(p @ b, [0.0, 0.0], atol=1e-12)
    assert not is_symmetric_positive_definite(p)
    assert 'not positive definite' in definiteness_problem(p)
    assert np.min(np.linalg.eigvalsh(gamma)) < 0  # Gamma itself is indefinite


@pytest.mark.parametrize('n', [1, 2, 3, 5])
def test_matches_scipy_for_random_stable_systems(n):
    rng = np.random.default_rng(n)
    a = rng.normal(size=(n, n))
    psi = a - (np.max(np.linalg.eigvals(a).real) + 1.0) * np.eye(n)  # Hurwitz
    q = rng.normal(size=(n, n))
    gamma = q @ q.T + np.eye(n)
    p = solve_lyapunov(psi, gamma)
    # scipy solves A X + X A^H = Q; with A = Psi^T, Q = -Gamma this is eq. 34.
    assert_allclose(p, solve_continuous_lyapunov(psi.T, -gamma), rtol=1e-9, atol=1e-12)
    assert is_symmetric_positive_definite(p)


def test_non_symmetric_gamma_gives_non_symmetric_p():
    psi, _ = error_dynamics(LP, LD)
    p = solve_lyapunov(psi, [[100.0, 50.0], [0.0, 100.0]])
    assert not is_symmetric_positive_definite(p)
    assert definiteness_problem(p) == 'not symmetric'


def test_singular_equation_and_bad_shapes_are_refused():
    with pytest.raises(LyapunovError, match='eigenvalues of Psi sum to zero'):
        solve_lyapunov([[0.0, 1.0], [-1.0, 0.0]], np.eye(2))  # +/- i: no unique solution
    with pytest.raises(LyapunovError, match='square'):
        solve_lyapunov([[0.0, 1.0]], np.eye(2))
    with pytest.raises(LyapunovError, match='shape of Psi'):
        solve_lyapunov(np.eye(2) * -1.0, np.eye(3))
    with pytest.raises(LyapunovError, match='finite'):
        solve_lyapunov([[np.nan, 1.0], [-1.0, -1.0]], np.eye(2))


def test_definiteness_helpers():
    assert is_symmetric_positive_definite(np.eye(3))
    assert not is_symmetric_positive_definite(np.diag([1.0, 0.0]))
    assert not is_symmetric_positive_definite(np.diag([1.0, -1.0]))
    assert not is_symmetric_positive_definite(np.ones((2, 3)))
    assert definiteness_problem(np.eye(2)) == ''
    assert 'non-finite' in definiteness_problem([[np.inf, 0.0], [0.0, 1.0]])


def test_rbf_layer_matches_the_gaussian_formula():
    centres = [-2.0, -1.0, 0.0, 1.0, 2.0]
    layer = GaussianRBF.diagonal(centres, 1.0, 2)
    assert layer.nodes == 5 and layer.dimension == 2
    assert_array_equal(layer.centres, np.repeat(np.array(centres)[:, None], 2, axis=1))
    for z in ([0.0, 0.0], [0.3, -1.2], [5.0, 2.0]):
        expected = [np.exp(-((z[0] - c) ** 2 + (z[1] - c) ** 2) / 2.0) for c in centres]
        assert_allclose(layer(z), expected, rtol=1e-14)
    assert_allclose(layer([1.0, 1.0])[3], 1.0)  # at a centre
    wide = GaussianRBF.diagonal(centres, 2.0, 2)
    assert_allclose(wide([1.0, 0.0])[2], np.exp(-1.0 / 8.0), rtol=1e-14)


def test_rbf_layer_refuses_bad_input():
    with pytest.raises(ValueError, match='width'):
        GaussianRBF.diagonal([0.0], 0.0, 2)
    with pytest.raises(ValueError, match='centres'):
        GaussianRBF([1.0, 2.0], 1.0)
    with pytest.raises(ValueError, match='2 elements'):
        GaussianRBF.diagonal([0.0], 1.0, 2)([1.0])


def test_adaptive_weights_forward_euler_and_projection():
    layer = GaussianRBF.diagonal([-1.0, 0.0, 1.0], 1.0, 2)
    net = AdaptiveRBF(layer, rate=1200.0)
    h = layer.evaluate((0.1, 0.2))
    proposed = net.propose(h, 0.5, 0.001)
    assert_array_equal(net.weights, [0.0, 0.0, 0.0])  # proposing stores nothing
    assert_allclose(proposed, 1200.0 * 0.5 * 0.001 * np.array(h), rtol=1e-15)
    net.commit(proposed)
    assert_allclose(net.output(h), np.dot(proposed, h), rtol=1e-15)
    bounded = AdaptiveRBF(layer, rate=1200.0, limit=0.1)
    step = bounded.propose(h, 5.0, 0.001)
    assert_allclose(np.linalg.norm(step), 0.1, rtol=1e-12)
    assert_allclose(step / np.linalg.norm(step), np.array(h) / np.linalg.norm(h), rtol=1e-12)
    bounded.commit(step)
    assert bounded.projected
    bounded.reset()
    assert_array_equal(bounded.weights, [0.0, 0.0, 0.0])
    assert not bounded.projected
