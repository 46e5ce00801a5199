"""The MPC's condensed QP on OSQP (docs/controllers.md, "MPC"): matrices per start phase, two stages, warm starts.

`CondensedQP` holds, per start phase, the move maps and the OSQP matrices of the QP over N moves
(in deviations from the target orbit) and solves it in two stages within a per-step iteration
budget: the input (and angle) bounds alone, then, only where that answer breaks the soft safe
envelope, the full QP with the envelope rows and their slack. The controller (`mpc.py`) calls it
only where the unconstrained optimum breaks a bound.
"""

from __future__ import annotations

import copy
from typing import Any, NamedTuple

import numpy as np

from ._periodic_lq import PeriodicModel

SLACK_LINEAR, SLACK_QUADRATIC = 1e4, 1e4  # exact penalty on the envelope slack (dimensionless)
OSQP_SETTINGS = {"verbose": False, "warm_starting": True, "polishing": False, "check_termination": 10,
                 "adaptive_rho": True}
# ADMM iterations a step may spend over its QP stages (the bounds-only solve, then the full one if the
# envelope binds; each gets at least MIN_ITERATIONS): a bound on the per-step solve time that does not
# depend on the machine's load. A solve cut short uses OSQP's last iterate, counted in `solver_failures`;
# one with no usable iterate (infeasible, non-finite) falls back to v = 0 (the periodic LQR move for
# prestabilised moves), counted too; the applied command is clipped to the bias and rate limits in any case.
ITERATION_BUDGET, MIN_ITERATIONS = 150, 30
INSTALL_HINT = 'the "mpc" controllers need the OSQP solver: pip install "bauv_gym[mpc]" (or pip install osqp)'


def _import_osqp():
    try:
        import osqp
    except ImportError as err:  # the extra is optional; say which one
        raise ImportError(INSTALL_HINT) from err
    return osqp


class _PhaseQP(NamedTuple):
    """The condensed QP from one start phase: move maps, constraint rows and the OSQP matrices."""

    Mx: np.ndarray  # (N, n): du = Mx dx0 + Mv v
    Mv: np.ndarray  # (N, N)
    Phi_rows: np.ndarray  # envelope rows' free part (dimensionless)
    Phi_angle: np.ndarray | None  # (N, n): the last model state at k = 1..N
    linear: np.ndarray  # (N, n): q = linear dx0 (zero for prestabilised moves)
    hessian: Any  # scipy.sparse, upper triangle, over (v, s)
    constraints: Any  # scipy.sparse: move (+ angle) rows, envelope rows, the slack's s >= 0
    envelope_map: np.ndarray  # (rows, N): the envelope rows' dependence on v


class CondensedQP:
    """The MPC's QP for every start phase, in moves v (plus slack s), on a `PeriodicModel`.

    'prestabilised': du_k = -K[p_k] dx_k + v_k (K: the periodic LQR gain of the same cost).
    Completing the squares with the periodic Riccati matrices turns the horizon cost into
    dx_0' P dx_0 + sum_k h_k v_k^2, h_k = r + b_k' P_{k+1} b_k: a diagonal Hessian, no linear
    term, and v = 0 (the infinite-horizon optimum) whenever no constraint binds.
    'plain': du_k = v_k, dense Hessian and a linear term. Constraints, affine in (dx_0, v), of
    which each step only changes the bounds: |u_k| <= input_limit; with `angle_limit` the last
    model state (the angle, in the rate-augmented model) |x_k[-1]| <= angle_limit, k = 1..N; soft
    envelope rows on the plant states every `envelope_every` steps, +- s; s >= 0.

    A start phase's matrices and its OSQP instance are set up when it is first solved (most
    steps need no QP, `free_response`); `spawn()` gives an instance with its own solvers and warm
    start that shares the (immutable) matrices, one per episode of a batch.
    """

    def __init__(self, model: PeriodicModel, riccati: np.ndarray, gains: np.ndarray, Q: np.ndarray, r: float,
                 horizon: int, input_limit: float, angle_limit: float | None, envelope: np.ndarray,
                 envelope_every: int, eps: float, prestabilised: bool = True):
        osqp = _import_osqp()
        self._osqp = osqp
        self.model, self.riccati, self.gains, self.Q, self.r = model, riccati, gains, Q, r
        self.steps = model.B.shape[0]
        self.horizon, self.input_limit, self.angle_limit = horizon, input_limit, angle_limit
        self.envelope = envelope  # (n_plant,), already the fraction of the env's
        self.rows = list(range(envelope_every, horizon + 1, envelope_every))
        self.eps, self.prestabilised = eps, prestabilised
        self.n_move_rows = horizon * (1 if angle_limit is None else 2)
        self.n_rows = self.n_move_rows + 2 * len(self.rows) * len(envelope) + 1
        self._phases: dict[int, _PhaseQP] = {}  # shared by spawned instances
        self.solvers: dict[int, Any] = {}  # own
        self._osqp_solved = osqp.SolverStatus.OSQP_SOLVED
        # an iterate worth applying: solved, solved inaccurate, cut short by the budget (never an
        # infeasibility certificate; a solve without one falls back to v = 0, `solve`)
        status = osqp.SolverStatus
        self._osqp_usable = (status.OSQP_SOLVED, status.OSQP_SOLVED_INACCURATE, status.OSQP_MAX_ITER_REACHED)
        self.last_info: tuple[str, int] = ("", 0)
        self.last_v = np.zeros(horizon + 1)
        self.last_y = self.cold_dual()

    def spawn(self) -> "CondensedQP":
        """The same QP with no solver set up and no warm start of its own (the matrices are shared)."""
        fresh = copy.copy(self)
        fresh.solvers = {}
        fresh.last_v, fresh.last_y = np.zeros(self.horizon + 1), self.cold_dual()
        return fresh

    def cold_dual(self) -> np.ndarray:
        """No constraint active, the slack row's dual balancing its price (a cold zero there costs 1000+ iterations)."""
        y = np.zeros(self.n_rows)
        y[-1] = -SLACK_LINEAR
        return y

    def phase(self, p0: int) -> _PhaseQP:
        if p0 not in self._phases:
            self._phases[p0] = self._condense(p0)
        return self._phases[p0]

    def _condense(self, p0: int) -> _PhaseQP:
        import scipy.sparse as sp

        A, B, N = self.model.A, self.model.B, self.horizon
        n = B.shape[1]
        n_plant = len(self.envelope)
        phases = (p0 + np.arange(N)) % self.steps
        Phi, Gam = np.eye(n), np.zeros((n, N))
        Phis, Gams = [Phi], [Gam]
        Mx, Mv, h = np.zeros((N, n)), np.zeros((N, N)), np.zeros(N)
        for k, p in enumerate(phases):
            K, b = (self.gains[p] if self.prestabilised else np.zeros(n)), B[p]
            Mx[k] = -K @ Phi
            Mv[k] = -K @ Gam
            Mv[k, k] += 1.0
            h[k] = self.r + b @ self.riccati[(p + 1) % self.steps] @ b
            A_cl = A[p] - np.outer(b, K)
            Phi, Gam = A_cl @ Phi, A_cl @ Gam
            Gam[:, k] += b
            Phis.append(Phi)
            Gams.append(Gam)
        scale = self.envelope[:, None]
        G = np.vstack([Gams[k][:n_plant] / scale for k in self.rows])  # state / bound, dimensionless
        Phi_rows = np.vstack([Phis[k][:n_plant] / scale for k in self.rows])
        if self.prestabilised:  # diagonal by construction; no linear term
            hessian = sp.diags(np.concatenate([2.0 * h, [2.0 * SLACK_QUADRATIC]]), format="csc")
            linear = np.zeros((N, n))
        else:  # plain moves: dense H and a linear term 2 F dx0
            P_end = self.riccati[(p0 + N) % self.steps]
            Q = self.Q
            H = self.r * np.eye(N) + sum(Gams[k].T @ Q @ Gams[k] for k in range(1, N)) + Gams[N].T @ P_end @ Gams[N]
            F = sum(Gams[k].T @ Q @ Phis[k] for k in range(1, N)) + Gams[N].T @ P_end @ Phis[N]
            dense = np.zeros((N + 1, N + 1))
            dense[:N, :N] = H + H.T
            dense[N, N] = 2.0 * SLACK_QUADRATIC
            hessian = sp.triu(sp.csc_matrix(dense), format="csc")
            linear = 2.0 * F
        ones = np.ones((G.shape[0], 1))
        blocks = [[Mv, np.zeros((N, 1))]]
        Phi_angle = None
        if self.angle_limit is not None:
            blocks.append([np.vstack([Gams[k][-1] for k in range(1, N + 1)]), np.zeros((N, 1))])
            Phi_angle = np.vstack([Phis[k][-1] for k in range(1, N + 1)])
        # the envelope rows relax with s: G v + s >= -1 - free_x (lower row), G v - s <= 1 - free_x (upper row)
        blocks += [[G, ones], [G, -ones], [np.zeros((1, N)), np.ones((1, 1))]]
        return _PhaseQP(Mx, Mv, Phi_rows, Phi_angle, linear, hessian, sp.csc_matrix(np.block(blocks)), G)

    def _solver(self, p0: int, box: bool = False):
        """Phase p0's OSQP instance: the full QP, or (`box`) the bounds alone over v (no envelope, no slack)."""
        key = (p0, box)
        if key not in self.solvers:
            qp = self.phase(p0)
            hessian, constraints, m = qp.hessian, qp.constraints, self.n_rows
            if box:
                N = self.horizon
                hessian, constraints, m = hessian[:N, :N].tocsc(), constraints[: self.n_move_rows, :N].tocsc(), self.n_move_rows
            solver = self._osqp.OSQP()
            solver.setup(hessian, np.zeros(hessian.shape[0]), constraints, -np.ones(m), np.ones(m),
                         eps_abs=self.eps, eps_rel=self.eps, **OSQP_SETTINGS)
            self.solvers[key] = solver
        return self.solvers[key]

    def set_up(self, p0: int, envelope: bool) -> None:
        """Phase p0's solvers for a step (once each; not part of a step's solve time)."""
        self._solver(p0, box=True)
        if envelope:
            self._solver(p0)

    def _run(self, solver, q, lower, upper, warm) -> tuple[Any, bool]:
        """One OSQP solve within what is left of the step's ITERATION_BUDGET (at least MIN_ITERATIONS)."""
        solver.update(q=q, l=lower, u=upper)
        solver.update_settings(max_iter=max(ITERATION_BUDGET - self.last_info[1], MIN_ITERATIONS))
        solver.warm_start(x=warm[0], y=warm[1])
        result = solver.solve(raise_error=False)
        self.last_info = (result.info.status, self.last_info[1] + result.info.iter)
        usable = (result.info.status_val in self._osqp_usable and result.x is not None
                  and np.all(np.isfinite(result.x)) and np.all(np.isfinite(result.y)))
        return (result if usable else None), result.info.status_val == self._osqp_solved

    def solve(self, p0: int, dx0: np.ndarray, x_orbit: np.ndarray, u_orbit: np.ndarray,
              warm: tuple[np.ndarray, np.ndarray] | None, envelope: bool = False) -> tuple[np.ndarray, bool]:
        """Deviations du (N,) from the orbit moves u_orbit (N,); x_orbit (N + 1, n): the orbit along the horizon.

        Two stages, the same optimum: first the bounds alone (no envelope rows, no slack: half the
        rows and no 1e4 price to balance); if its solution meets every envelope row with s = 0 it
        is the full QP's optimum too (the full QP's cost is at least the bounds-only minimum, and
        this point attains it), otherwise the full QP, warm-started from it. `envelope`: go to the
        full QP at once (the unconstrained loop already breaks an envelope row).
        """
        qp, N, n_move = self.phase(p0), self.horizon, self.n_move_rows
        free_u = u_orbit + qp.Mx @ dx0  # u_k when v = 0
        lower = [-self.input_limit - free_u]
        upper = [self.input_limit - free_u]
        if self.angle_limit is not None:
            free_angle = x_orbit[1:, -1] + qp.Phi_angle @ dx0
            lower.append(-self.angle_limit - free_angle)
            upper.append(self.angle_limit - free_angle)
        # soft envelope: -1 <= (x_orbit + Phi dx0 + Gamma v) / e_max <= 1, softened by s
        n_plant = len(self.envelope)
        free_x = (x_orbit[self.rows, :n_plant] / self.envelope).reshape(-1) + qp.Phi_rows @ dx0
        linear = qp.linear @ dx0
        if warm is None:  # cold: v = 0, no constraint active
            warm = (np.zeros(N + 1), self.cold_dual())
        self.last_info = ("", 0)
        if not envelope:
            result, ok = self._run(self._solver(p0, box=True), linear, np.concatenate(lower), np.concatenate(upper),
                                   (warm[0][:N], warm[1][:n_move]))
            if result is not None and np.all(np.abs(free_x + qp.envelope_map @ result.x) <= 1.0):
                self.last_v = np.append(result.x, 0.0)
                self.last_y = self.cold_dual()
                self.last_y[:n_move] = result.y
                return qp.Mx @ dx0 + qp.Mv @ result.x, ok
            if result is not None:  # the envelope binds: the full QP from this point, envelope rows inactive
                warm = (np.append(result.x, 0.0), np.concatenate([result.y, self.cold_dual()[n_move:]]))
        lower += [-1.0 - free_x, np.full(free_x.size, -np.inf), [0.0]]
        upper += [np.full(free_x.size, np.inf), 1.0 - free_x, [np.inf]]
        result, ok = self._run(self._solver(p0), np.append(linear, SLACK_LINEAR), np.concatenate(lower),
                               np.concatenate(upper), warm)
        self.last_v = result.x if result is not None else np.zeros(N + 1)
        self.last_y = result.y if result is not None else warm[1]
        return qp.Mx @ dx0 + qp.Mv @ self.last_v[:N], ok

    def free_warm_start(self, free_moves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The unconstrained optimum as a warm start (after steps that needed no QP): v = 0 for
        prestabilised moves, the free moves themselves for plain ones; no constraint active."""
        x = np.zeros(self.horizon + 1)
        if not self.prestabilised:
            x[: self.horizon] = free_moves
        return x, self.cold_dual()

    def shifted_warm_start(self) -> tuple[np.ndarray, np.ndarray]:
        """Primal and dual of the last solve moved one step on (the move rows shift; the others keep theirs)."""
        N = self.horizon
        x = np.zeros(N + 1)
        x[: N - 1] = self.last_v[1:N]
        x[N] = self.last_v[N]
        y = self.last_y.copy()
        for start in range(0, self.n_move_rows, N):
            y[start : start + N - 1] = self.last_y[start + 1 : start + N]
        return x, y
