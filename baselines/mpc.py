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

Condensed form (`_mpc_qp.CondensedQP`), OSQP instances per start phase (the phase-dependent B[p]
changes the matrices), each set up the first time its phase needs a QP; each step updates only
q, l, u and warm-starts from the previous solution shifted by one step. Most steps need no QP:
with no constraint binding, the QP's solution is the periodic LQR loop (`free_response`, a
precomputed linear map of the state), so each step first checks that loop's moves, angles and
envelope rows against the bounds, and OSQP runs only where one is violated (the convex QP's
optimum otherwise). Where it runs, it solves the bounds alone first and the full QP (envelope rows
and slack) only where that answer breaks the envelope, within ITERATION_BUDGET ADMM iterations a
step (a bound on the solve time; a cut-short solve's last iterate, clipped to the limits, is used).
A transport delay (env kwarg `actuator_delay_steps`) is compensated by predicting the state over
the commands in flight; an actuator lag (`actuator_time_constant`) is a model state
(`lag_augmented`), run by the controller.

One source for one episode or many: `_step` takes N episodes' observations at once (the observer,
delay prediction, orbit and the unconstrained check as arrays, then OSQP per episode where needed,
each episode with its own solvers and warm start; `_mpc_batch._Episodes`); the single-env `act` is
the batch of one, and `batch(n)` gives an `_mpc_batch.MPCBatch`. The oracle designs each episode on its vehicle's true plant and
drawn disturbance (`known_load_forcing`): `vector_env.true_plants[i]` / `true_disturbances[i]`.
"""

from __future__ import annotations

import collections
import math
import time
from typing import Any, ClassVar, NamedTuple

import numpy as np

from bauv_gym.envs import EFFORT_WEIGHT

from . import register_controller
from ._design import check_design_keys, non_negative_int, positive_float
from ._mpc_batch import MPCBatch, _Episodes
from ._mpc_qp import ITERATION_BUDGET, MIN_ITERATIONS, OSQP_SETTINGS, CondensedQP, _import_osqp
from ._periodic_lq import (
    OrbitResponse,
    PeriodicModel,
    effort_weight,
    free_response,
    known_load_forcing,
    lag_augmented,
    optimal_orbit_map,
    orbit_response,
    output_weight,
    periodic_gains,
    periodic_model,
    periodic_riccati,
    rate_augmented,
)
from .base import Controller

__all__ = ["MPC", "MPCBatch", "MPCOracle", "CondensedQP", "ITERATION_BUDGET", "MIN_ITERATIONS", "OSQP_SETTINGS",
           "ModelPredictiveController", "actuator_limits"]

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
    "rate_weight": ("with a rate limit R: weight of (dbeta / (R T_c))^2 relative to the env's effort term, > 0, "
                    "or 'auto' (2 without sensor noise, NOISY_RATE_WEIGHT with it)"),
    "state_weight": "weight of (x_i / envelope_i)^2 on the plant states other than the output, >= 0 (0: the env's cost)",
}
DEFAULT_DESIGN = {
    "horizon_periods": 3,
    "effort_scale": 1.0,
    "disturbance": "periodic",
    "observer_gain": 0.3,
    "envelope_fraction": 0.9,
    "envelope_every": 4,
    "eps": 1e-3,
    "reference_model": "ramp",
    "moves": "auto",  # prestabilised without a rate limit, plain with one (fewer iterations when bounds bind)
    "rate_weight": "auto",
    "state_weight": 0.0,  # the env's reward as it is; see docs for the D_0 case it does not fix
}
# the rate weight where the env declares sensor noise (`realism.noise_std`): at 2 the noise-driven moves
# hit the rate limit on most steps (OSQP on 60-100 % of them) and most realistic dive episodes are lost;
# 4: the fewest failures, then the best return, of 2 / 4 / 8 / 16 on the validation split
# (agents.splits, seeds 930000-930005 per plane; docs/controllers.md, "MPC")
QUIET_RATE_WEIGHT, NOISY_RATE_WEIGHT = 2.0, 4.0
DESIGN_CACHE = 64  # designs kept per controller (the oracle: one per true plant and load; fixed cases repeat)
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


class MPCDesign(NamedTuple):
    """Everything the MPC derives from one plant (and, for the oracle, one known load); immutable."""

    model: PeriodicModel  # the plant's sampled model (observer, delay prediction); D includes a known load
    design_model: PeriodicModel  # with the lag / last angle as states when the actuator has them
    lag: tuple[float, float] | None  # (phi, gamma) of the actuator lag, or None
    rate_augmented: bool
    riccati: np.ndarray
    gains: np.ndarray
    orbit: OrbitResponse
    free: np.ndarray  # (P, m, n_d): `free_response`
    qp: CondensedQP  # template; each episode spawns its own solvers


class ModelPredictiveController(Controller):
    """Shared machinery of "mpc" (nominal model) and "mpc-oracle" (the episode's true plant)."""

    planes = ("dive", "yaw")
    observation_mode = "state"
    knows_truth: ClassVar[bool] = False  # the oracle: designed on each episode's true plant and load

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
        noisy = bool(np.any(np.asarray(getattr(getattr(self._env_base, "realism", None), "noise_std", 0.0)) > 0.0))
        if isinstance(d["rate_weight"], str) and d["rate_weight"] != "auto":
            raise ValueError(f"rate_weight={d['rate_weight']!r} is not valid; give 'auto' or a finite number > 0")
        self.rate_weight = (positive_float("rate_weight", d["rate_weight"]) if d["rate_weight"] != "auto"
                            else NOISY_RATE_WEIGHT if noisy else QUIET_RATE_WEIGHT)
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
        self._designs: collections.OrderedDict = collections.OrderedDict()  # (fins, load) -> MPCDesign
        self.nominal_design = self._design_for(self.nominal_plant)
        self._use(self.nominal_design)

    def nominal_plant_model_output(self) -> np.ndarray:
        from bauv_gym.linearize import linear_model

        return linear_model(self.nominal_plant).C

    def _design_for(self, plant, known_load: np.ndarray | None = None) -> MPCDesign:
        """The design for `plant` with `known_load` (P, n) added to D (the oracle's true disturbance); cached."""
        key = (plant.fins.as_matrix().tobytes(), None if known_load is None else np.asarray(known_load).tobytes())
        if key in self._designs:
            self._designs.move_to_end(key)
            return self._designs[key]
        model = periodic_model(plant, self.control_period)  # the plant: observer and delay prediction
        if known_load is not None:
            model = model._replace(D=model.D + known_load)
        steps, n = model.B.shape
        horizon = self.horizon_periods * steps
        C = model.C
        # the env's tracking term; optionally a weight on the other states (a steadier, smaller-angle
        # target at some cost in the env's reward; off by default)
        Q_plant = self.q * np.outer(C, C) + np.diag(self.state_weight * (C == 0) / self.envelope**2)
        design, Q, r_input = model, Q_plant, self.r
        lag = None
        if self.time_constant > 0.0:  # the applied angle lags the command: a state, with the effort on it
            design, phi, gamma = lag_augmented(design, self.time_constant)
            lag = (phi, gamma)
            Q = np.pad(Q, ((0, 1), (0, 1)))
            Q[-1, -1] = self.r
        input_limit, angle_limit = self.max_bias_angle, None
        # input = change of command, the command a state: with a rate limit (its bound), and with a
        # lag (the weight alone, on the rate the lag can follow, beta_max / tau: without it the
        # env-weight design commands bang-bang through the lag and the dive loop is lost)
        rate_scale = self.rate_limit if math.isfinite(self.rate_limit) else (
            self.max_bias_angle / self.time_constant if lag is not None else None)
        augmented = rate_scale is not None
        if augmented:
            design = rate_augmented(design)
            Q = np.pad(Q, ((0, 1), (0, 1)))
            if lag is None:
                Q[-1, -1] = self.r  # the env's effort term, on the angle now a state
            r_input = self.rate_weight * EFFORT_WEIGHT / (rate_scale * self.control_period) ** 2
            input_limit, angle_limit = self.rate_limit * self.control_period, self.max_bias_angle
        riccati = periodic_riccati(design, Q, r_input)
        gains = periodic_gains(design, riccati, r_input)
        orbit = orbit_response(optimal_orbit_map(design, Q, self.q, r_input), design.D, design.C, n)
        qp = CondensedQP(design, riccati, gains, Q, r_input, horizon, input_limit, angle_limit, self.envelope,
                         self.envelope_every, self.eps, self.moves == "prestabilised")
        free = free_response(design, gains, horizon, qp.rows, self.envelope, angle_limit is not None)
        result = MPCDesign(model, design, lag, augmented, riccati, gains, orbit, free, qp)
        self._designs[key] = result
        while len(self._designs) > DESIGN_CACHE:
            self._designs.popitem(last=False)
        return result

    def _use(self, design: MPCDesign) -> None:
        """The design's pieces as attributes (what the tests and docs read: model, design_model, lag, qp ...)."""
        self.model, self.design_model, self.lag = design.model, design.design_model, design.lag
        self.rate_augmented, self.riccati, self.gains, self.qp = design.rate_augmented, design.riccati, design.gains, design.qp
        self.steps, self.n = design.model.B.shape
        self.horizon = self.horizon_periods * self.steps

    def _episode_design(self, plant, disturbance) -> MPCDesign:
        """The nominal design; the oracle's for the episode's true plant and drawn disturbance."""
        if not self.knows_truth:
            return self.nominal_design
        load = None if disturbance is None else known_load_forcing(plant, self.control_period, disturbance)
        return self._design_for(plant, load)

    def _reset(self) -> None:
        base = self._env_base  # the oracle: the truth of the episode just drawn
        design = self._episode_design(base.true_plant, getattr(base, "true_disturbance", None))
        self._use(design)
        self._episodes = _Episodes([design], self.delay_steps)

    def _reset_member(self, env, index: int) -> None:
        base = env.unwrapped
        design = self._episode_design(base.true_plants[index], base.true_disturbances[index])
        self._use(design)
        self._episodes = _Episodes([design], self.delay_steps)

    def __copy__(self):
        """A copy with its own episode state (solvers, warm start, estimate): `predict` and batches use copies."""
        fresh = object.__new__(type(self))
        fresh.__dict__.update(self.__dict__)
        fresh._episodes = _Episodes(list(self._episodes.designs), self.delay_steps)
        return fresh

    def batch(self, n: int) -> "MPCBatch":
        return MPCBatch(self, n)

    @property
    def solver_failures(self) -> int:
        """Non-converged OSQP solves (their last iterate was used; v = 0 where none was usable) since the last reset."""
        return int(self._episodes.failures[0])

    def solve_time_stats(self) -> dict[str, float]:
        """Median and 99th percentile of the per-step QP time (s) since the last reset: wall clock and
        this thread's CPU time (the wall figure includes preemption by other load); with how often
        OSQP ran (the other steps' unconstrained optimum was feasible: `_step`)."""
        return self._episodes.solve_time_stats(0)

    def _act(self, obs: np.ndarray) -> float:
        return float(self._step(self._episodes, obs[None, :])[0])

    @staticmethod
    def _seen(lag: tuple[float, float] | None, applied, command):
        """(angle the plant sees over a step on average, lag output at its end) for a held command."""
        if lag is None:
            return command, command
        phi, gamma = lag
        return gamma * applied + (1.0 - gamma) * command, phi * applied + (1.0 - phi) * command

    def _step(self, ep: _Episodes, obs: np.ndarray) -> np.ndarray:
        """Bias angles (N,) for observations (N, obs_dim) of the N episodes in `ep` (one source for one or N)."""
        wall, cpu = time.perf_counter(), time.thread_time()
        first = ep.designs[0]  # what the settings fix (sizes, limits, actuator model) is the same in every design
        qp, lag = first.qp, first.lag
        (steps, n), T, H = first.model.B.shape, self.control_period, qp.horizon
        at = ep.index
        x, reference = obs[:, 5 : 5 + n], obs[:, 1]
        angle = np.mod(np.arctan2(obs[:, 3], obs[:, 4]), 2.0 * math.pi)
        phase = np.rint(angle / (2.0 * math.pi) * steps).astype(np.int64) % steps
        rate = np.zeros(ep.n)
        if ep.previous is not None:  # residual of the last step: the disturbance seen
            x_prev, p_prev, reference_prev = ep.previous
            seen, ep.applied = self._seen(lag, ep.applied, ep.commands[:, 0])  # command that left the delay line
            predicted = np.einsum("kij,kj->ki", ep.A[at, p_prev], x_prev) + ep.B[at, p_prev] * seen[:, None] + ep.D[at, p_prev]
            if self.disturbance == "periodic":
                change = self.observer_gain * (x - predicted - ep.d[at, p_prev])
                ep.d[at, p_prev] += change
                ep.orbit_x += np.einsum("kqij,kj->kqi", ep.step_x[at, p_prev], change)
                ep.orbit_u += np.einsum("kqj,kj->kq", ep.step_u[at, p_prev], change)
            else:
                change = self.observer_gain * (x - predicted - ep.d[:, 0])
                ep.d += change[:, None, :]
                ep.orbit_x += np.einsum("kqij,kj->kqi", ep.const_x, change)
                ep.orbit_u += np.einsum("kqj,kj->kq", ep.const_u, change)
            if self.reference_model == "ramp":
                rate = (reference - reference_prev) / T
        # the state when this command takes effect: the commands still in flight go first
        x_start, lag_start, p0 = x.copy(), ep.applied, phase
        for j in range(1, self.delay_steps + 1):
            seen, lag_start = self._seen(lag, lag_start, ep.commands[:, j])
            x_start = (np.einsum("kij,kj->ki", ep.A[at, p0], x_start) + ep.B[at, p0] * seen[:, None]
                       + ep.D[at, p0] + ep.d[at, p0])
            p0 = (p0 + 1) % steps
        # relative to a reference moving at `rate` (the output does not feed back: A C' = C'), the
        # ramp is one more constant forcing, -C' rate T per step, and the set point is 0; the orbit
        # is linear in the forcing: orbit(D) + orbit(d) (kept) + rate T orbit(-C')
        ramp = rate * T
        reference_start = reference + ramp * self.delay_steps
        extra = ([lag_start] if lag is not None else []) + ([ep.commands[:, -1]] if first.rate_augmented else [])
        if extra:
            x_start = np.column_stack([x_start, *extra])
        x_orbit = ep.base_x + ep.orbit_x + ramp[:, None, None] * ep.ramp_x
        u_orbit = ep.base_u + ep.orbit_u + ramp[:, None] * ep.ramp_u
        e_out = first.design_model.C
        along = (p0[:, None] + np.arange(H + 1)) % steps
        dx0 = x_start - reference_start[:, None] * e_out - x_orbit[at, p0]
        x_along = x_orbit[at[:, None], along] + (reference_start[:, None] + ramp[:, None] * np.arange(H + 1))[:, :, None] * e_out
        u_along = u_orbit[at[:, None], along[:, :-1]]
        # the unconstrained optimum (the periodic LQR loop); where it meets every constraint with no
        # slack it is the QP's solution, and OSQP runs only for the others
        free = np.einsum("kij,kj->ki", ep.free[at, p0], dx0)
        feasible = np.all(np.abs(u_along + free[:, :H]) <= qp.input_limit, axis=1)
        rows = H
        if qp.angle_limit is not None:
            feasible &= np.all(np.abs(x_along[:, 1:, -1] + free[:, H : 2 * H]) <= qp.angle_limit, axis=1)
            rows = 2 * H
        envelope_now = (x_along[:, qp.rows, : len(qp.envelope)] / qp.envelope).reshape(ep.n, -1) + free[:, rows:]
        envelope_ok = np.all(np.abs(envelope_now) <= 1.0, axis=1)
        feasible &= envelope_ok
        du0 = free[:, 0].copy()
        ep.shared_times.append((time.perf_counter() - wall, time.thread_time() - cpu))
        step_number = len(ep.shared_times) - 1
        for i in np.flatnonzero(~feasible):
            member_qp = ep.qps[i]
            warm = ep.warm[i] if ep.warm[i] is not None else member_qp.free_warm_start(free[i, :H])
            member_qp.set_up(int(p0[i]), not envelope_ok[i])  # a phase's first QP: once, not part of a step's solve time
            wall_i, cpu_i = time.perf_counter(), time.thread_time()
            du, ok = member_qp.solve(int(p0[i]), dx0[i], x_along[i], u_along[i], warm, not envelope_ok[i])
            ep.osqp_times[i].append((step_number, time.perf_counter() - wall_i, time.thread_time() - cpu_i))
            du0[i] = du[0]  # not solved to tolerance: OSQP's last iterate (v = 0 if none usable: infeasible, not finite), counted
            ep.failures[i] += not ok
            ep.warm[i] = member_qp.shifted_warm_start()
        for i in np.flatnonzero(feasible):
            ep.warm[i] = None
        move = u_orbit[at, p0] + du0
        if first.rate_augmented:
            step = self.rate_limit * T
            beta = np.clip(ep.commands[:, -1] + np.clip(move, -step, step), -self.max_bias_angle, self.max_bias_angle)
        else:
            beta = np.clip(move, -self.max_bias_angle, self.max_bias_angle)
        ep.previous = (x.copy(), phase, reference.copy())
        ep.commands[:, :-1] = ep.commands[:, 1:]
        ep.commands[:, -1] = beta
        return beta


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
    """UPPER BOUND, not a baseline: the same MPC designed at every reset on the episode's true plant
    and, with the realism layer, its drawn disturbance (`known_load_forcing`)."""

    name = "mpc-oracle"
    observes = ("ORACLE: as mpc, plus the episode's true plant and drawn disturbance (env.unwrapped.true_plant, "
                "true_disturbance); an upper bound, not a baseline")
    knows_truth = True

    def __init__(self, env, **design: Any):
        self._env_base = env.unwrapped
        super().__init__(env, **design)

