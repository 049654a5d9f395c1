"""
Constrained model predictive control of the linear quarter car, solved by OSQP.

At each controller sample the law solves, over ``H`` steps of the controller period
``T``, the quadratic program::

    min  sum_{k=0}^{H-1} q_a a_k^2 + q_t x1_k^2 + q_d x3_k^2 + r u_k^2
         + x_H' P x_H + rho sum_k s_k^2
    s.t. x_{k+1} = Ad x_k + Bd u_k + Ed w_k,   a_k = C_a x_k + D_a u_k,
         |u_k| <= F_max,   |x1_k| <= d_max + s_k,   s_k >= 0

with the LQR weights of :mod:`.linear_design` (the same cost, so that LQR and MPC differ
only by the constraints and the preview), the discrete Riccati solution ``P`` of that cost
as the terminal weight (the unconstrained MPC is then the LQR law), and the travel limit
softened by a slack ``s`` of weight ``rho`` so that the problem stays feasible when a bump
is larger than the travel can take. ``w_k`` is the road velocity (m/s) over the horizon:
zero without preview, the road ahead with preview.

The states are eliminated (the condensed form), so the decision variables are the ``H``
forces and ``H`` slacks; the Hessian is fixed, and only the linear term and nothing else
changes between samples, so OSQP is set up once and warm-started from the last solution.

Most samples need no solver: the unconstrained optimum ``U* = -H^-1 q`` is two fixed gains
on the state and the road ahead, and where ``U*`` keeps every force and travel limit with
zero slack it is the QP's solution (it minimises the cost over a larger set, and the slack
cost is least at zero), exactly instead of to OSQP's tolerance. Only the other samples go
to OSQP, warm-started from its own last solution (measured on class D at three force
weights: warm-starting from ``U*`` instead, or from zero, took as many iterations). On the
tuning roads at the default gains every sample is unconstrained, and the forces OSQP
returned for them differed from ``U*`` by at most 0.3 mN.

Reference: J. B. Rawlings, D. Q. Mayne, M. M. Diehl, *Model Predictive Control: Theory,
Computation, and Design*, 2nd ed., Nob Hill 2017, ch. 1-2 (the linear-quadratic MPC and
its terminal cost); road preview for active suspensions: M. Tomizuka, "Optimum linear
preview control with application to vehicle suspension", ASME J. Dyn. Syst. Meas. Control
98(3), 1976.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from suspension_control.linear_design import discretise, LinearQuarterCar, lqr_cost, LqrWeights


#: The unit (N) of the force variables inside the QP.
FORCE_SCALE = 1000.0
#: ``last_status`` of a solve whose unconstrained optimum kept every limit (OSQP not called).
UNCONSTRAINED = 'unconstrained optimum'
#: OSQP's absolute and relative tolerance: a solution is defined to this, and inputs that
#: differ in their last bits (a batch's arithmetic) may give solutions as far apart.
SOLVER_TOLERANCE = 1e-6


@dataclass(frozen=True)
class MpcSettings:
    """
    The MPC's horizon, period and limits (SI units).

    ``horizon`` H (steps of ``period`` T, s), ``force_limit`` F_max (N), ``travel_limit``
    d_max (m), ``slack_weight`` rho (1/m^2) on the travel beyond d_max, ``max_iterations``
    OSQP's bound on the iterations of one solve (a bound on the solve time; reached, the
    solve fails).
    """

    horizon: int
    period: float
    force_limit: float
    travel_limit: float
    slack_weight: float
    max_iterations: int = 4000


def stage_cost(car: LinearQuarterCar, weights: LqrWeights,
               period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(Q, R, N) T``: the LQR cost of one period ``T`` (s) with the input held."""
    q, r, n = lqr_cost(car, weights)
    return q * period, r * period, n * period


def discrete_lqr(car: LinearQuarterCar, weights: LqrWeights,
                 period: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``(P, K_d)`` of the discrete LQR of the MPC's stage cost at ``period`` (s).

    ``P`` (4x4) solves the discrete Riccati equation with the cross term (scipy's
    ``solve_discrete_are``); ``K_d = (R + B' P B)^-1 (B' P A + N')`` (1x4), ``u = -K_d x``.
    """
    a_d, b_d, _ = discretise(car, period)
    return discrete_lqr_of(a_d, b_d, *stage_cost(car, weights, period))


def discrete_lqr_of(a_d: np.ndarray, b_d: np.ndarray, q_d: np.ndarray, r_d: np.ndarray,
                    n_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``(P, K_d)`` of the discrete LQR of ``x_{k+1} = Ad x_k + Bd u_k``, any size.

    The stage cost ``x'Q x + u'R u + 2 x'N u`` (one period's); see :func:`discrete_lqr`.
    """
    from scipy.linalg import solve_discrete_are

    terminal = solve_discrete_are(a_d, b_d, q_d, r_d, s=n_d)
    gain = np.linalg.solve(r_d + b_d.T @ terminal @ b_d, b_d.T @ terminal @ a_d + n_d.T)
    return terminal, gain


class MpcProblem:
    """
    The condensed QP of one MPC, set up once in OSQP and re-solved at each sample.

    Parameters
    ----------
    car : LinearQuarterCar
        The linear model.
    weights : LqrWeights
        The stage cost (the LQR's).
    settings : MpcSettings
        Horizon, period and limits.

    Notes
    -----
    :meth:`of_matrices` builds the same QP on any linear model with several forces,
    disturbances and travels (a vehicle model's): the decision variables are then the
    forces of each step in turn, ``(u_0^1 .. u_0^m, u_1^1, ...)``, and one slack per step
    and travel; the road velocities ``w`` are ordered the same way.

    """

    def __init__(self, car: LinearQuarterCar, weights: LqrWeights,
                 settings: MpcSettings) -> None:
        discrete = discretise(car, settings.period)
        stage = stage_cost(car, weights, settings.period)
        travel = np.array([[1.0, 0.0, 0.0, 0.0]])   # x1, the travel
        self._build(discrete, stage, travel, np.array([settings.force_limit]),
                    np.array([settings.travel_limit]), settings)

    @classmethod
    def of_matrices(cls, discrete: tuple[np.ndarray, np.ndarray, np.ndarray],
                    stage: tuple[np.ndarray, np.ndarray, np.ndarray], travel: np.ndarray,
                    force_limits, travel_limits, settings: MpcSettings) -> 'MpcProblem':
        """
        Return the QP of a linear model with several forces, disturbances and travels.

        Parameters
        ----------
        discrete : tuple of ndarray
            ``(Ad, Bd, Ed)``, n x n, n x m, n x q: the model held over ``settings.period``.
        stage : tuple of ndarray
            ``(Q, R, N) T``: one period's cost, n x n, m x m, n x m.
        travel : ndarray
            p x n: the rows of the travels ``d = C_d x`` kept within ``travel_limits``.
        force_limits, travel_limits : sequence of float
            ``F_max`` (N) of each force, ``d_max`` (m) of each travel.
        settings : MpcSettings
            Horizon, period, slack weight and iterations (its own limits are not read).

        """
        problem = cls.__new__(cls)
        problem._build(discrete, stage, np.asarray(travel, dtype=float),
                       np.asarray(force_limits, dtype=float),
                       np.asarray(travel_limits, dtype=float), settings)
        return problem

    def _build(self, discrete, stage_terms, travel, force_limits, travel_limits,
               settings: MpcSettings) -> None:
        from scipy import sparse

        self.settings = settings
        horizon = settings.horizon
        a_d, b_d, e_d = discrete
        q_d, r_d, n_d = stage_terms
        terminal, gain = discrete_lqr_of(a_d, b_d, q_d, r_d, n_d)
        #: K_d (m x n) of the discrete LQR law u = -K_d x whose cost-to-go is the terminal
        #: weight: the unconstrained MPC, and a fallback when a solve fails.
        self.terminal_gain = gain
        size, forces, roads = a_d.shape[0], b_d.shape[1], e_d.shape[1]
        travels = travel.shape[0]
        #: Forces per step, and the forces' and slacks' counts over the horizon.
        self.forces = forces
        count_u, count_s = horizon * forces, horizon * travels
        # x_k = Phi_k x0 + Gu_k U + Gw_k W for k = 0..H (rows stacked per k).
        powers = [np.eye(size)]
        for _ in range(horizon):
            powers.append(a_d @ powers[-1])
        phi = np.vstack(powers)
        g_u = np.zeros(((horizon + 1) * size, count_u))
        g_w = np.zeros(((horizon + 1) * size, horizon * roads))
        for k in range(1, horizon + 1):
            for j in range(k):
                g_u[k * size:(k + 1) * size, j * forces:(j + 1) * forces] = \
                    powers[k - 1 - j] @ b_d
                g_w[k * size:(k + 1) * size, j * roads:(j + 1) * roads] = \
                    powers[k - 1 - j] @ e_d
        # The quadratic form in z_k = (x_k, u_k): stage cost, then the terminal one.
        stage = np.block([[q_d, n_d], [n_d.T, r_d]])
        hessian = np.zeros((count_u, count_u))
        self._linear_x = np.zeros((count_u, size))
        self._linear_w = np.zeros((count_u, horizon * roads))
        for k in range(horizon + 1):
            rows = slice(k * size, (k + 1) * size)
            select_u = np.zeros((forces, count_u))
            weight = stage
            if k == horizon:
                weight = np.zeros((size + forces, size + forces))
                weight[:size, :size] = terminal
            else:
                select_u[:, k * forces:(k + 1) * forces] = np.eye(forces)
            # z_k = M_x x0 + M_u U + M_w W
            m_u = np.vstack([g_u[rows], select_u])
            m_x = np.vstack([phi[rows], np.zeros((forces, size))])
            m_w = np.vstack([g_w[rows], np.zeros((forces, horizon * roads))])
            hessian += m_u.T @ weight @ m_u
            self._linear_x += m_u.T @ weight @ m_x
            self._linear_w += m_u.T @ weight @ m_w
        # Decision variables (U, s): the slack's weight, and the constraints.
        full = np.zeros((count_u + count_s, count_u + count_s))
        full[:count_u, :count_u] = hessian
        full[count_u:, count_u:] = np.eye(count_s) * settings.slack_weight
        travel_rows = np.zeros((count_s, size * (horizon + 1)))
        for k in range(horizon):
            travel_rows[k * travels:(k + 1) * travels, k * size:(k + 1) * size] = travel
        self._travel_x = travel_rows @ phi
        self._travel_w = travel_rows @ g_w
        travel_u = travel_rows @ g_u
        eye_u, eye_s = np.eye(count_u), np.eye(count_s)
        constraints = np.block([
            [eye_u, np.zeros((count_u, count_s))],    # |u_k| <= F_max
            [travel_u, -eye_s],                        # d_k - s_k <= d_max
            [travel_u, eye_s],                         # d_k + s_k >= -d_max
            [np.zeros((count_s, count_u)), eye_s],     # s_k >= 0
        ])
        self._force_limits = np.tile(force_limits, horizon)
        self._travel_limits = np.tile(travel_limits, horizon)
        # The unconstrained optimum U* = -H^-1 (L_x x0 + L_w w) as two gains, and the travels
        # it gives: where U* keeps every limit with zero slack, it is the QP's solution.
        # Stacked in one matrix on (x0, w), one product per sample: (U*, travels of U*).
        free = -np.linalg.solve(hessian, np.hstack([self._linear_x, self._linear_w]))
        self._free = np.vstack([free, np.hstack([self._travel_x, self._travel_w])
                                + travel_u @ free])
        self._free_limits = np.concatenate([np.tile(force_limits, horizon),
                                            np.tile(travel_limits, horizon)])
        # OSQP converges in far fewer iterations on unit-sized variables: forces in units of
        # FORCE_SCALE, slacks in units of the travel limit (measured: 1150 -> see docs).
        scale = np.concatenate([np.full(count_u, FORCE_SCALE), self._travel_limits])
        full = full * np.outer(scale, scale)
        constraints = constraints * scale[np.newaxis, :]
        row_scale = np.concatenate([np.full(count_u, 1.0 / FORCE_SCALE),
                                    1.0 / self._travel_limits, 1.0 / self._travel_limits,
                                    np.full(count_s, 1.0)])
        constraints = constraints * row_scale[:, np.newaxis]
        self._scale = scale
        self._row_scale = row_scale
        self._hessian = full
        self._constraints = constraints
        self._lower, self._upper = self._bounds(np.zeros(size), np.zeros(horizon * roads))
        self._lower, self._upper = self._lower * row_scale, self._upper * row_scale
        self._matrices = (sparse.csc_matrix(np.triu(full)), sparse.csc_matrix(constraints))
        self._setup()

    def _setup(self) -> None:
        import osqp

        self._solver = osqp.OSQP()
        self._solver.setup(self._matrices[0], np.zeros(self._hessian.shape[0]),
                           self._matrices[1], self._lower, self._upper,
                           verbose=False, warm_starting=True, polishing=False,
                           eps_abs=SOLVER_TOLERANCE, eps_rel=SOLVER_TOLERANCE,
                           max_iter=self.settings.max_iterations)
        self._used = False
        self.last_status = ''
        self.last_iterations = 0

    def restart(self) -> None:
        """
        Forget the warm start: the next solve is that of a problem just set up.

        OSQP also adapts its step size rho as it solves; a new setup (a few ms) resets it
        too, so that a restarted solve repeats the first one exactly.
        """
        if self._used:
            self._setup()

    def _bounds(self, x0: np.ndarray, preview: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        limits, travels = self._force_limits, self._travel_limits
        free = self._travel_x @ x0 + self._travel_w @ preview
        big = np.full(len(travels), np.inf)
        lower = np.concatenate([-limits, -big, -travels - free, np.zeros(len(travels))])
        upper = np.concatenate([limits, travels - free, big, big])
        return lower, upper

    def linear_term(self, x0: np.ndarray, preview: np.ndarray) -> np.ndarray:
        """Return the QP's linear term for the state ``x0`` and the road velocities ahead."""
        return np.concatenate([self._linear_x @ x0 + self._linear_w @ preview,
                               np.zeros(len(self._travel_limits))])

    def solve(self, x0, preview=None) -> np.ndarray:
        """
        Return the optimal forces ``u_0 .. u_{H-1}`` (N) from the state ``x0``.

        ``preview`` holds the road velocity (m/s) over the horizon (default none: zeros),
        each step's disturbances in turn. Several forces: each step's in turn, ``u_0`` the
        first :attr:`forces` values: the unconstrained optimum where it keeps every limit
        (``last_status`` :data:`UNCONSTRAINED`), else OSQP's. Raises RuntimeError if OSQP
        does not report a solution.
        """
        x0 = np.asarray(x0, dtype=float)
        count_u = len(self._force_limits)
        preview = np.zeros(self._linear_w.shape[1]) if preview is None else \
            np.asarray(preview, dtype=float)
        free = self._free @ np.concatenate((x0, preview))
        free_u = free[:count_u]
        if (np.abs(free) <= self._free_limits).all():
            self.last_status = UNCONSTRAINED
            self.last_iterations = 0
            return free_u
        lower, upper = self._bounds(x0, preview)
        self._solver.update(q=self.linear_term(x0, preview) * self._scale,
                            l=lower * self._row_scale, u=upper * self._row_scale)
        self._used = True
        result = self._solver.solve(raise_error=False)  # the status is checked below
        self.last_status = result.info.status
        self.last_iterations = result.info.iter
        if result.x is None or result.info.status_val not in (1, 2):  # solved (inaccurate)
            raise RuntimeError(f'OSQP: {result.info.status}')
        return np.clip(result.x[:count_u] * FORCE_SCALE, -self._force_limits,
                       self._force_limits)
