"""Linear MPC on the env's own periodic linear model, solved by OSQP; and its perfect-model oracle.

Formulation (docs/controllers.md, "MPC"): at each step, with the measured state x, the reference
r (obs[1]) and the fin phase p (obs[3:5]); observation="state", designed from the nominal plant,

1. disturbance estimate: d[p] <- d[p] + L (x - A x_prev - B[p] beta_prev - D[p] - d[p]), the
   steady-state Kalman filter of a random-walk disturbance seen through the exactly measured
   state; one row per fin phase ("periodic", default) or one for all ("constant");
2. reference: assumed to keep its observed rate (backward difference); relative to it the ramp is
   one more constant forcing and the set point is 0 (the output does not feed back);
3. target: the periodic orbit (x_s, u_s) that minimises the env's own stage cost
   q (y - r)^2 + r_b beta^2 on x' = A x + B[p] beta + D[p] + d[p] (`_periodic_lq.optimal_orbit_map`);
4. QP over N moves in deviations from the orbit, cost sum_k dx_k' Q dx_k + r du_k^2 + dx_N' P dx_N,
   P the periodic Riccati matrix, so with no constraint active the first move is the
   infinite-horizon optimum of the env's cost; |beta_k| <= beta_max; the safe envelope softened by
   one slack s >= 0. With an actuator rate limit R the model is augmented with the last angle and
   the input is its change (`rate_augmented`): |dbeta_k| <= R T_c are bounds on the input, and a
   rate weight enters the cost (the env's reward has none; without it the design's own moves
   need ~10 rad/s).

Condensed form, one OSQP instance per start phase (the phase-dependent B[p] changes the
matrices), all set up once per model (per episode for the oracle); each step updates only q, l, u
and warm-starts from the previous solution shifted by one step. A transport delay (env kwarg
`actuator_delay_steps`) is compensated by predicting the state over the commands in flight; an
actuator lag (`actuator_time_constant`) is a model state (`lag_augmented`), run by the controller.
"""

from __future__ import annotations

import collections
import math
import time
from typing import Any

import numpy as np

from bauv_gym.envs import EFFORT_WEIGHT

from . import register_controller
from ._design import check_design_keys, non_negative_int, positive_float
from ._periodic_lq import (
    PeriodicModel,
    effort_weight,
    optimal_orbit_map,
    output_weight,
    periodic_gains,
    periodic_model,
    periodic_riccati,
    lag_augmented,
    rate_augmented,
)
from .base import Controller

DESIGN_ARGUMENTS = {
    "horizon_periods": "prediction horizon in fin periods (N = periods x steps per period), integer >= 1",
    "effort_scale": "multiplier on the env's effort weight (1 = the env's reward), > 0",
    "disturbance": "'periodic' (one disturbance per fin phase) or 'constant'",
    "observer_gain": "disturbance-filter gain L per update, in (0, 1]",
    "envelope_fraction": "soft state bound as a fraction of the env's safe envelope, in (0, 1]",
    "envelope_every": "soft envelope rows every this many predicted steps, integer >= 1",
    "eps": "OSQP absolute and relative tolerance, > 0",
    "reference_model": "'ramp' (the reference keeps its observed rate) or 'hold' (constant over the horizon)",
    "moves": "QP variables: 'prestabilised' (du = -K dx + v, diagonal Hessian), 'plain' (du itself) or 'auto'",
    "rate_weight": "with a rate limit R: weight of (dbeta / (R T_c))^2 relative to the env's effort term, > 0",
    "state_weight": "weight of (x_i / envelope_i)^2 on the plant states other than the output, >= 0 (0: the env's cost)",
}
DEFAULT_DESIGN = {
    "horizon_periods": 3,
    "effort_scale": 1.0,
    "disturbance": "periodic",
    "observer_gain": 0.3,
    "envelope_fraction": 0.9,
    "envelope_every": 4,
    "eps": 1e-4,
    "reference_model": "ramp",
    "moves": "auto",  # prestabilised without a rate limit, plain with one (fewer iterations when bounds bind)
    "rate_weight": 2.0,
    "state_weight": 0.0,  # the env's reward as it is; see docs for the D_0 case it does not fix
}
SLACK_LINEAR, SLACK_QUADRATIC = 1e4, 1e4  # exact penalty on the envelope slack (dimensionless)
OSQP_SETTINGS = {"verbose": False, "warm_starting": True, "polishing": False, "max_iter": 1000,
                 "check_termination": 10, "adaptive_rho": True}
INSTALL_HINT = 'the "mpc" controllers need the OSQP solver: pip install "bauv_gym[mpc]" (or pip install osqp)'


def _import_osqp():
    try:
        import osqp
    except ImportError as err:  # the extra is optional; say which one
        raise ImportError(INSTALL_HINT) from err
    return osqp


def actuator_limits(base) -> tuple[float, int, float]:
    """(rate limit rad/s, delay steps, time constant s) of the env's actuator; (inf, 0, 0) without one.

    Read from the env's public `actuator_rate_limit` / `actuator_delay_steps` /
    `actuator_time_constant`, or from its `realism.actuator` settings; the controller is designed
    from them, like the bias limit.
    """
    settings = getattr(getattr(base, "realism", None), "actuator", None)
    rate = getattr(base, "actuator_rate_limit", getattr(settings, "rate_limit", math.inf))
    delay = getattr(base, "actuator_delay_steps", getattr(settings, "delay_steps", 0))
    tau = getattr(base, "actuator_time_constant", getattr(settings, "time_constant", 0.0))
    rate = math.inf if rate is None else float(rate)
    return rate, int(delay or 0), float(tau or 0.0)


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
    """

    def __init__(self, model: PeriodicModel, riccati: np.ndarray, gains: np.ndarray, Q: np.ndarray, r: float,
                 horizon: int, input_limit: float, angle_limit: float | None, envelope: np.ndarray,
                 envelope_every: int, eps: float, prestabilised: bool = True):
        osqp = _import_osqp()
        import scipy.sparse as sp

        A, B = model.A, model.B
        self.steps, n = B.shape
        self.horizon, self.input_limit, self.angle_limit = horizon, input_limit, angle_limit
        self.envelope = envelope  # (n_plant,), already the fraction of the env's
        n_plant = len(envelope)
        self.rows = list(range(envelope_every, horizon + 1, envelope_every))
        N = horizon
        self.Mx, self.Mv, self.Phi_rows, self.Phi_angle, self.linear = [], [], [], [], []
        self.solvers = []
        for p0 in range(self.steps):
            phases = (p0 + np.arange(N)) % self.steps
            Phi, Gam = np.eye(n), np.zeros((n, N))
            Phis, Gams = [Phi], [Gam]
            Mx, Mv, h = np.zeros((N, n)), np.zeros((N, N)), np.zeros(N)
            for k, p in enumerate(phases):
                K, b = (gains[p] if prestabilised else np.zeros(n)), B[p]
                Mx[k] = -K @ Phi
                Mv[k] = -K @ Gam
                Mv[k, k] += 1.0
                h[k] = r + b @ riccati[(p + 1) % self.steps] @ b
                A_cl = A[p] - np.outer(b, K)
                Phi, Gam = A_cl @ Phi, A_cl @ Gam
                Gam[:, k] += b
                Phis.append(Phi)
                Gams.append(Gam)
            scale = envelope[:, None]
            G = np.vstack([Gams[k][:n_plant] / scale for k in self.rows])  # state / bound, dimensionless
            self.Phi_rows.append(np.vstack([Phis[k][:n_plant] / scale for k in self.rows]))
            self.Mx.append(Mx)
            self.Mv.append(Mv)
            if prestabilised:  # diagonal by construction; no linear term
                hessian = sp.diags(np.concatenate([2.0 * h, [2.0 * SLACK_QUADRATIC]]), format="csc")
                self.linear.append(np.zeros((N, n)))
            else:  # plain moves: dense H and a linear term 2 F dx0
                P_end = riccati[(p0 + N) % self.steps]
                H = r * np.eye(N) + sum(Gams[k].T @ Q @ Gams[k] for k in range(1, N)) + Gams[N].T @ P_end @ Gams[N]
                F = sum(Gams[k].T @ Q @ Phis[k] for k in range(1, N)) + Gams[N].T @ P_end @ Phis[N]
                dense = np.zeros((N + 1, N + 1))
                dense[:N, :N] = H + H.T
                dense[N, N] = 2.0 * SLACK_QUADRATIC
                hessian = sp.triu(sp.csc_matrix(dense), format="csc")
                self.linear.append(2.0 * F)
            ones = np.ones((G.shape[0], 1))
            blocks = [[Mv, np.zeros((N, 1))]]
            if angle_limit is not None:
                angle_rows = np.vstack([Gams[k][-1] for k in range(1, N + 1)])
                self.Phi_angle.append(np.vstack([Phis[k][-1] for k in range(1, N + 1)]))
                blocks.append([angle_rows, np.zeros((N, 1))])
            blocks += [[G, -ones], [G, ones], [np.zeros((1, N)), np.ones((1, 1))]]
            A_con = sp.csc_matrix(np.block(blocks))
            m = A_con.shape[0]
            solver = osqp.OSQP()
            solver.setup(hessian, np.zeros(N + 1), A_con, -np.ones(m), np.ones(m), eps_abs=eps, eps_rel=eps, **OSQP_SETTINGS)
            self.solvers.append(solver)
        self.n_move_rows = N * (1 if angle_limit is None else 2)
        self.n_rows = m
        self._osqp_solved = osqp.SolverStatus.OSQP_SOLVED
        self.last_info: tuple[str, int] = ("", 0)

    def solve(self, p0: int, dx0: np.ndarray, x_orbit: np.ndarray, u_orbit: np.ndarray,
              warm: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, bool]:
        """Deviations du (N,) from the orbit moves u_orbit (N,); x_orbit (N + 1, n): the orbit along the horizon."""
        free_u = u_orbit + self.Mx[p0] @ dx0  # u_k when v = 0
        lower = [-self.input_limit - free_u]
        upper = [self.input_limit - free_u]
        if self.angle_limit is not None:
            free_angle = x_orbit[1:, -1] + self.Phi_angle[p0] @ dx0
            lower.append(-self.angle_limit - free_angle)
            upper.append(self.angle_limit - free_angle)
        # soft envelope: -1 <= (x_orbit + Phi dx0 + Gamma v) / e_max <= 1, softened by s
        n_plant = len(self.envelope)
        free_x = (x_orbit[self.rows, :n_plant] / self.envelope).reshape(-1) + self.Phi_rows[p0] @ dx0
        lower += [-1.0 - free_x, np.full(free_x.size, -np.inf), [0.0]]
        upper += [np.full(free_x.size, np.inf), 1.0 - free_x, [np.inf]]
        solver = self.solvers[p0]
        q_qp = np.concatenate([self.linear[p0] @ dx0, [SLACK_LINEAR]])
        solver.update(q=q_qp, l=np.concatenate(lower), u=np.concatenate(upper))
        if warm is None:  # cold: v = 0, no constraint active, the slack row's dual balancing its price
            warm = (np.zeros(self.horizon + 1), np.zeros(self.n_rows))
            warm[1][-1] = -SLACK_LINEAR
        solver.warm_start(x=warm[0], y=warm[1])
        result = solver.solve(raise_error=False)
        self.last_info = (result.info.status, result.info.iter)
        ok = result.info.status_val == self._osqp_solved
        finite = result.x is not None and np.all(np.isfinite(result.x)) and np.all(np.isfinite(result.y))
        self.last_v = result.x if finite else np.zeros(self.horizon + 1)
        self.last_y = result.y if finite else warm[1]
        return self.Mx[p0] @ dx0 + self.Mv[p0] @ self.last_v[: self.horizon], ok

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


class ModelPredictiveController(Controller):
    """Shared machinery of "mpc" (nominal model) and "mpc-oracle" (the episode's true plant)."""

    planes = ("dive", "yaw")
    observation_mode = "state"

    def _design(self, **design: Any) -> None:
        check_design_keys(self.name, design, DESIGN_ARGUMENTS)
        _import_osqp()
        d = {**DEFAULT_DESIGN, **design}
        self.horizon_periods = non_negative_int("horizon_periods", d["horizon_periods"], 64)
        if self.horizon_periods < 1:
            raise ValueError("horizon_periods=0 is not valid; it must be an integer in [1, 64]")
        self.effort_scale = positive_float("effort_scale", d["effort_scale"])
        if d["disturbance"] not in ("periodic", "constant"):
            raise ValueError(f"disturbance={d['disturbance']!r} is not valid; choose 'periodic' or 'constant'")
        self.disturbance = d["disturbance"]
        self.observer_gain = positive_float("observer_gain", d["observer_gain"], 1.0 + 1e-12)
        self.envelope_fraction = positive_float("envelope_fraction", d["envelope_fraction"], 1.0 + 1e-12)
        self.envelope_every = max(non_negative_int("envelope_every", d["envelope_every"], 10**6), 1)
        self.eps = positive_float("eps", d["eps"])
        if d["reference_model"] not in ("ramp", "hold"):
            raise ValueError(f"reference_model={d['reference_model']!r} is not valid; choose 'ramp' or 'hold'")
        self.reference_model = d["reference_model"]
        if d["moves"] not in ("prestabilised", "plain", "auto"):
            raise ValueError(f"moves={d['moves']!r} is not valid; choose 'prestabilised', 'plain' or 'auto'")
        self.rate_weight = positive_float("rate_weight", d["rate_weight"])
        self.state_weight = float(d["state_weight"])
        if not (math.isfinite(self.state_weight) and self.state_weight >= 0.0):
            raise ValueError(f"state_weight={d['state_weight']!r} is not valid; it must be a finite number >= 0")
        base = self._env_base
        self.q = output_weight(base.spec_plane.error_scale)
        self.r = effort_weight(EFFORT_WEIGHT, self.max_bias_angle) * self.effort_scale
        self.rate_limit, self.delay_steps, self.time_constant = actuator_limits(base)
        constrained_rate = math.isfinite(self.rate_limit)
        self.moves = d["moves"] if d["moves"] != "auto" else ("plain" if constrained_rate else "prestabilised")
        n = len(self.nominal_plant_model_output())
        self.envelope = np.asarray(base.spec_plane.envelope[:n], dtype=float) * self.envelope_fraction
        self._built_for = None
        self._build(self.nominal_plant)

    def nominal_plant_model_output(self) -> np.ndarray:
        from bauv_gym.linearize import linear_model

        return linear_model(self.nominal_plant).C

    def _build(self, plant) -> None:
        """Model, Riccati matrices, orbit map and the OSQP instances for `plant` (once per plant)."""
        key = plant.fins.as_matrix().tobytes()
        if key == self._built_for:
            return
        self.model = periodic_model(plant, self.control_period)  # the plant: observer and delay prediction
        self.steps, self.n = self.model.B.shape
        self.horizon = self.horizon_periods * self.steps
        C = self.model.C
        # the env's tracking term; optionally a weight on the other states (a steadier, smaller-angle
        # target at some cost in the env's reward; off by default)
        Q_plant = self.q * np.outer(C, C) + np.diag(self.state_weight * (C == 0) / self.envelope**2)
        design, Q, r_input = self.model, Q_plant, self.r
        self.lag = None
        if self.time_constant > 0.0:  # the applied angle lags the command: a state, with the effort on it
            design, phi, gamma = lag_augmented(design, self.time_constant)
            self.lag = (phi, gamma)
            Q = np.pad(Q, ((0, 1), (0, 1)))
            Q[-1, -1] = self.r
        input_limit, angle_limit = self.max_bias_angle, None
        # input = change of command, the command a state: with a rate limit (its bound), and with a
        # lag (the weight alone, on the rate the lag can follow, beta_max / tau: without it the
        # env-weight design commands bang-bang through the lag and the dive loop is lost)
        rate_scale = self.rate_limit if math.isfinite(self.rate_limit) else (
            self.max_bias_angle / self.time_constant if self.lag is not None else None)
        self.rate_augmented = rate_scale is not None
        if self.rate_augmented:
            design = rate_augmented(design)
            Q = np.pad(Q, ((0, 1), (0, 1)))
            if self.lag is None:
                Q[-1, -1] = self.r  # the env's effort term, on the angle now a state
            r_input = self.rate_weight * EFFORT_WEIGHT / (rate_scale * self.control_period) ** 2
            input_limit, angle_limit = self.rate_limit * self.control_period, self.max_bias_angle
        self.design_model = design
        self.riccati = periodic_riccati(self.design_model, Q, r_input)
        self.gains = periodic_gains(self.design_model, self.riccati, r_input)
        self.orbit_map = optimal_orbit_map(self.design_model, Q, self.q, r_input)
        self.qp = CondensedQP(self.design_model, self.riccati, self.gains, Q, r_input, self.horizon, input_limit,
                              angle_limit, self.envelope, self.envelope_every, self.eps, self.moves == "prestabilised")
        self._built_for = key

    def _reset(self) -> None:
        self.d = np.zeros((self.steps, self.n))  # disturbance estimate, per fin phase
        self._commands = collections.deque([0.0] * (self.delay_steps + 1), maxlen=self.delay_steps + 1)
        self._previous: tuple[np.ndarray, int, float] | None = None  # (x, phase, reference) at the last act
        self._warm: tuple[np.ndarray, np.ndarray] | None = None
        self._applied = 0.0  # the lag's output a at the current step start (own model; 0 at rest)
        self.solve_times: list[float] = []  # s per OSQP update + solve, wall clock
        self.solve_cpu_times: list[float] = []  # the same in this thread's CPU time (no preemption)
        self.solver_failures = 0

    def _phase(self, obs: np.ndarray) -> int:
        angle = math.atan2(obs[3], obs[4]) % (2.0 * math.pi)
        return int(round(angle / (2.0 * math.pi) * self.steps)) % self.steps

    def _act(self, obs: np.ndarray) -> float:
        model, steps, T = self.model, self.steps, self.control_period
        x, reference, phase = obs[5 : 5 + self.n], float(obs[1]), self._phase(obs)
        rate = 0.0
        if self._previous is not None:  # residual of the last step: the disturbance seen
            x_prev, p_prev, reference_prev = self._previous
            applied, self._applied = self._seen(self._applied, self._commands[0])  # command that left the delay line
            residual = x - (model.A[p_prev] @ x_prev + model.B[p_prev] * applied + model.D[p_prev])
            if self.disturbance == "periodic":
                self.d[p_prev] += self.observer_gain * (residual - self.d[p_prev])
            else:
                self.d += self.observer_gain * (residual - self.d[p_prev])
            if self.reference_model == "ramp":
                rate = (reference - reference_prev) / T
        forcing = model.D + self.d
        # the state when this command takes effect: the commands still in flight go first
        x_start, lag_start, p0 = x.copy(), self._applied, phase
        for command in list(self._commands)[1:]:
            seen, lag_start = self._seen(lag_start, command)
            x_start = model.A[p0] @ x_start + model.B[p0] * seen + forcing[p0]
            p0 = (p0 + 1) % steps
        # relative to a reference moving at `rate` (the output does not feed back: A C' = C'), the
        # ramp is one more constant forcing, -C' rate T per step, and the set point is 0
        reference_start = reference + rate * T * self.delay_steps
        forcing_rel = forcing - np.outer(np.ones(steps), model.C) * (rate * T)
        extra = [lag_start] if self.lag is not None else []
        if self.rate_augmented:
            extra.append(self._commands[-1])
        augmented = bool(extra)
        if augmented:
            x_start = np.concatenate([x_start, extra])
            forcing_rel = np.concatenate([forcing_rel, np.zeros((steps, len(extra)))], axis=1)
        e_out = self.design_model.C
        x_orbit, u_orbit = self.orbit_map.orbit(0.0, forcing_rel)
        along = (p0 + np.arange(self.horizon + 1)) % steps
        dx0 = x_start - e_out * reference_start - x_orbit[p0]
        x_along = x_orbit[along] + np.outer(reference_start + rate * T * np.arange(self.horizon + 1), e_out)
        wall, cpu = time.perf_counter(), time.thread_time()
        du, ok = self.qp.solve(p0, dx0, x_along, u_orbit[along[:-1]], self._warm)
        self.solve_cpu_times.append(time.thread_time() - cpu)
        self.solve_times.append(time.perf_counter() - wall)
        move = u_orbit[p0] + du[0]  # not solved to tolerance: OSQP's last iterate (v = 0 if not finite), counted
        self.solver_failures += not ok
        self._warm = self.qp.shifted_warm_start()
        if self.rate_augmented:
            step = self.rate_limit * T
            move = float(np.clip(move, -step, step))
            beta = float(np.clip(self._commands[-1] + move, -self.max_bias_angle, self.max_bias_angle))
        else:
            beta = float(np.clip(move, -self.max_bias_angle, self.max_bias_angle))
        self._previous = (x.copy(), phase, reference)
        self._commands.append(beta)
        return beta

    def _seen(self, applied: float, command: float) -> tuple[float, float]:
        """(angle the plant sees over a step on average, lag output at its end) for a held command."""
        if self.lag is None:
            return command, command
        phi, gamma = self.lag
        return gamma * applied + (1.0 - gamma) * command, phi * applied + (1.0 - phi) * command

    def solve_time_stats(self) -> dict[str, float]:
        """Median and 99th percentile of the per-step OSQP update + solve (s) since the last reset:
        wall clock, and this thread's CPU time (the wall figure includes preemption by other load)."""
        wall, cpu = np.asarray(self.solve_times), np.asarray(self.solve_cpu_times)
        if wall.size == 0:
            return {"median": math.nan, "p99": math.nan, "cpu_median": math.nan, "cpu_p99": math.nan, "steps": 0}
        return {"median": float(np.median(wall)), "p99": float(np.percentile(wall, 99)),
                "cpu_median": float(np.median(cpu)), "cpu_p99": float(np.percentile(cpu, 99)), "steps": int(wall.size)}


@register_controller
class MPC(ModelPredictiveController):
    """Linear MPC designed from the env's nominal plant only (a baseline)."""

    name = "mpc"
    observes = "full plant state (dive: w, q, z, theta; yaw: v, r, psi), the reference and the fin phase"

    def __init__(self, env, **design: Any):
        self._env_base = env.unwrapped  # read at design only: error scale, envelope, actuator limits
        super().__init__(env, **design)


@register_controller
class MPCOracle(ModelPredictiveController):
    """UPPER BOUND, not a baseline: the same MPC given the episode's true plant at every reset."""

    name = "mpc-oracle"
    observes = "ORACLE: as mpc, plus the episode's true plant (env.unwrapped.true_plant); an upper bound, not a baseline"

    def __init__(self, env, **design: Any):
        self._env_base = env.unwrapped
        super().__init__(env, **design)

    def _reset(self) -> None:
        self._build(self._env_base.true_plant)  # the truth of the episode just drawn
        super()._reset()
