"""
The linear quarter car the model-based laws are designed on, and their gains.

The nonlinear plant (cubic spring, asymmetric damper, friction) is linearised at its nominal
point: the linear spring ``k_s``, the mean damping ``c_s = (C_s1 + C_s2) / 2``, no friction,
the nominal sprung mass. In the standard quarter-car form the state is::

    x = (x_c - x_w,  x_c',  x_w - x_g,  x_w')      travel (m), body velocity (m/s),
                                                  tire deflection (m), wheel velocity (m/s)

with the actuator force ``u`` (N) and the road velocity ``w = x_g'`` (m/s) as inputs::

    x1' = x2 - x4
    x2' = (-k_s x1 - c_s (x2 - x4) + u) / m_s
    x3' = x4 - w
    x4' = ( k_s x1 + c_s (x2 - x4) - k_t x3 - c_t (x4 - w) - u) / m_u

i.e. ``x' = A x + B u + E w``. The body acceleration is ``a = C_a x + D_a u`` (the second
row of ``A`` and ``1 / m_s``). On a road of ISO 8608 class ``Gq(n0)`` driven at speed ``V``,
the road velocity is close to white noise of intensity ``(2 pi n0)^2 Gq(n0) V`` (m^2/s):
the Kalman filter's process noise.

The gains come from python-control (``lqr``, ``dlqe``), a maintained implementation of the
Riccati solutions, rather than from numerics written here.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

#: State names of the standard form, in order.
STATES = ('travel', 'body_velocity', 'tire_deflection', 'wheel_velocity')


@dataclass(frozen=True)
class LinearQuarterCar:
    """
    The quarter car's linear parameters (SI units).

    ``sprung_mass`` m_s (kg), ``unsprung_mass`` m_u (kg), ``spring`` k_s (N/m), ``damping``
    c_s (N s/m), ``tire_stiffness`` k_t (N/m), ``tire_damping`` c_t (N s/m).
    """

    sprung_mass: float
    unsprung_mass: float
    spring: float
    damping: float
    tire_stiffness: float
    tire_damping: float

    @classmethod
    def of(cls, params, sprung_mass: float | None = None) -> 'LinearQuarterCar':
        """
        Linearise validated plant parameters (read by attribute) at their nominal point.

        The damping is the mean of extension and compression; the cubic spring and the
        friction are dropped. ``sprung_mass`` (kg) overrides the nominal mass.
        """
        mass = params.sprung_mass if sprung_mass is None else sprung_mass
        return cls(mass, params.unsprung_mass, params.spring_linear,
                   0.5 * (params.damping_extension + params.damping_compression),
                   params.tire_stiffness, params.tire_damping)

    @classmethod
    def of_context(cls, context, sprung_mass: float | None = None) -> 'LinearQuarterCar':
        """
        Return the linear car of one controller's ``PlantContext`` (read by attribute).

        Its nominal mass, spring, mean damping and wheel; ``sprung_mass`` (kg) overrides
        the mass.
        """
        mass = context.mass_nominal if sprung_mass is None else sprung_mass
        return cls(mass, context.unsprung_mass, context.spring, context.damping,
                   context.tire_stiffness, context.tire_damping)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(A, B, E)`` of ``x' = A x + B u + E w`` (shapes 4x4, 4x1, 4x1)."""
        m_s, m_u = self.sprung_mass, self.unsprung_mass
        k_s, c_s = self.spring, self.damping
        k_t, c_t = self.tire_stiffness, self.tire_damping
        a = np.array([
            [0.0, 1.0, 0.0, -1.0],
            [-k_s / m_s, -c_s / m_s, 0.0, c_s / m_s],
            [0.0, 0.0, 0.0, 1.0],
            [k_s / m_u, c_s / m_u, -k_t / m_u, -(c_s + c_t) / m_u],
        ])
        b = np.array([[0.0], [1.0 / m_s], [0.0], [-1.0 / m_u]])
        e = np.array([[0.0], [0.0], [-1.0], [c_t / m_u]])
        return a, b, e

    def body_acceleration(self) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(C_a, D_a)`` with ``a = C_a x + D_a u`` (1x4, 1x1)."""
        a, b, _ = self.matrices()
        return a[1:2, :], b[1:2, :]


@dataclass(frozen=True)
class LqrWeights:
    """
    Weights of ``J = int q_a a^2 + q_t x1^2 + q_d x3^2 + r u^2 dt``.

    ``body_acceleration`` q_a (1/(m/s^2)^2), ``travel`` q_t (1/m^2), ``tire_deflection``
    q_d (1/m^2), ``force`` r (1/N^2). Only their ratios matter.
    """

    body_acceleration: float
    travel: float
    tire_deflection: float
    force: float


def lqr_cost(car: LinearQuarterCar,
             weights: LqrWeights) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return ``(Q, R, N)`` of ``J = int x'Qx + u'Ru + 2 x'Nu dt`` for ``weights``.

    The body acceleration depends on ``u``: ``q_a a^2 = q_a (C_a x + D_a u)^2`` puts
    ``q_a C_a' C_a`` in Q, ``q_a D_a^2`` in R and the cross term ``q_a C_a' D_a`` in N.
    """
    c_a, d_a = car.body_acceleration()
    q = weights.body_acceleration * c_a.T @ c_a
    q[0, 0] += weights.travel
    q[2, 2] += weights.tire_deflection
    r = weights.force + weights.body_acceleration * d_a.T @ d_a
    n = weights.body_acceleration * c_a.T @ d_a
    return q, r, n


def lqr_gain(car: LinearQuarterCar, weights: LqrWeights) -> np.ndarray:
    """
    Return the state-feedback gain ``K`` (1x4) of ``u = -K x`` minimising the LQR cost.

    Solved by ``control.lqr`` with the cross term N (scipy's Riccati solver).
    """
    import control  # python-control: imported on use, so the laws without it start faster

    a, b, _ = car.matrices()
    q, r, n = lqr_cost(car, weights)
    # scipy's Riccati solver: slycot's warns (as an error under pytest) on weights that
    # span many decades, where scipy's solution is still checked by the closed loop.
    gain, _, _ = control.lqr(a, b, q, r, n, method='scipy')
    return np.asarray(gain, dtype=float)


def road_velocity_intensity(gq: float, speed: float, n0: float = 0.1) -> float:
    """
    White-noise intensity (m^2/s) of the road velocity on an ISO 8608 road.

    ``(2 pi n0)^2 Gq(n0) V`` for the displacement PSD ``Gq(n0) (n0 / n)^2`` (m^3) at
    ``speed`` V (m/s) and the reference spatial frequency n0 (cycles/m).
    """
    return (2.0 * math.pi * n0) ** 2 * gq * speed


def discretise(car: LinearQuarterCar, period: float) -> tuple[np.ndarray, ...]:
    """
    Return ``(Ad, Bd, Ed)``: the model with ``u`` and ``w`` held over ``period`` (s).

    Exact zero-order-hold discretisation by the matrix exponential of the augmented system.
    """
    return discretise_matrices(*car.matrices(), period)


def discretise_matrices(a: np.ndarray, b: np.ndarray, e: np.ndarray,
                        period: float) -> tuple[np.ndarray, ...]:
    """
    Return ``(Ad, Bd, Ed)`` of ``x' = A x + B u + E w`` with ``u`` and ``w`` held over ``period``.

    Any number of states, inputs ``u`` (the columns of ``B``) and disturbances ``w`` (of
    ``E``): the exact zero-order hold of :func:`discretise`, for a vehicle model's matrices.
    """
    from scipy.linalg import expm

    inputs = np.hstack([b, e])
    size, count, forces = a.shape[0], inputs.shape[1], b.shape[1]
    augmented = np.zeros((size + count, size + count))
    augmented[:size, :size] = a
    augmented[:size, size:] = inputs
    exp = expm(augmented * period)
    return exp[:size, :size], exp[:size, size:size + forces], exp[:size, size + forces:]


def measurement_model(car: LinearQuarterCar) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``(C_y, D_y)`` of the realistic sensor set: ``y = (a_body, travel)``.

    ``y = C_y x + D_y u``: the body accelerometer reads ``C_a x + D_a u`` (m/s^2), the
    travel sensor ``x1`` (m).
    """
    c_a, d_a = car.body_acceleration()
    c_y = np.vstack([c_a, np.array([[1.0, 0.0, 0.0, 0.0]])])
    d_y = np.vstack([d_a, np.zeros((1, 1))])
    return c_y, d_y


def kalman_gains(car: LinearQuarterCar, period: float, road_intensity: float,
                 accelerometer_noise: float, travel_noise: float) -> tuple[np.ndarray, ...]:
    """
    Return the steady-state Kalman gains ``(L, M, P)`` of the discretised model.

    Parameters
    ----------
    car : LinearQuarterCar
        The linear model.
    period : float
        The filter's sample period (s).
    road_intensity : float
        White-noise intensity of the road velocity (m^2/s), e.g.
        :func:`road_velocity_intensity`; held over a period its variance is
        ``intensity / period``.
    accelerometer_noise, travel_noise : float
        Standard deviation of one sample of each sensor's noise (m/s^2, m).

    Returns
    -------
    L : ndarray (4x2)
        The predictor gain of ``control.dlqe``: ``x-[n+1] = Ad x-[n] + Bd u[n] +
        L (y[n] - C_y x-[n] - D_y u[n])``.
    M : ndarray (4x2)
        The filter gain ``P C_y' (C_y P C_y' + R)^-1`` with ``L = Ad M``: the estimate
        given the latest sample, ``x[n] = x-[n] + M (y[n] - C_y x-[n] - D_y u[n])``.
    P : ndarray (4x4)
        The predicted error covariance (m, m/s squared).

    Notes
    -----
    Solved by ``control.dlqe(Ad, Ed, C_y, W / period, diag(sigma^2))``.

    """
    import control

    a_d, _, e_d = discretise(car, period)
    c_y, _ = measurement_model(car)
    process = np.array([[road_intensity / period]])
    noise = np.diag([accelerometer_noise ** 2, travel_noise ** 2])
    predictor, covariance, _ = control.dlqe(a_d, e_d, c_y, process, noise)
    covariance = np.asarray(covariance, dtype=float)
    innovation = c_y @ covariance @ c_y.T + noise
    filter_gain = np.linalg.solve(innovation.T, (covariance @ c_y.T).T).T
    return np.asarray(predictor, dtype=float), filter_gain, covariance
