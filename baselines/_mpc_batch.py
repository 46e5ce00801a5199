"""Per-episode state of a batch of MPC episodes and the batch policy (docs/controllers.md, "MPC").

`_Episodes` holds N episodes' observer, delay line, orbit, QP solvers, warm starts and timing as
arrays with a leading episode axis; `ModelPredictiveController._step` (`mpc.py`) steps them all at
once, and the single-env controller is the batch of one. `MPCBatch` is the `BatchPolicy` of
`controller.batch(n)`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .base import BatchPolicy, checked_batch_size

if TYPE_CHECKING:
    from .mpc import ModelPredictiveController, MPCDesign


class _Episodes:
    """The per-episode state of a batch of N episodes (arrays with a leading episode axis).

    The single-env controller holds one of N = 1 and runs the same `_step` as a batch.
    """

    def __init__(self, designs: list[MPCDesign], delay_steps: int):
        self.designs = designs
        self.n = n = len(designs)
        first = designs[0]
        self.shared = all(d is first for d in designs)

        def stack(get):
            return np.broadcast_to(get(first), (n, *np.shape(get(first)))) if self.shared else np.stack([get(d) for d in designs])

        self.A = stack(lambda d: d.model.A)
        self.B = stack(lambda d: d.model.B)
        self.D = stack(lambda d: d.model.D)
        self.free = stack(lambda d: d.free)
        self.base_x, self.base_u = stack(lambda d: d.orbit.base_x), stack(lambda d: d.orbit.base_u)
        self.ramp_x, self.ramp_u = stack(lambda d: d.orbit.ramp_x), stack(lambda d: d.orbit.ramp_u)
        self.step_x, self.step_u = stack(lambda d: d.orbit.step_x), stack(lambda d: d.orbit.step_u)
        self.const_x, self.const_u = stack(lambda d: d.orbit.const_x), stack(lambda d: d.orbit.const_u)
        steps, n_plant = first.model.B.shape
        self.index = np.arange(n)
        self.d = np.zeros((n, steps, n_plant))  # disturbance estimate, per fin phase
        self.orbit_x = np.zeros(self.base_x.shape)  # the orbit's response to d (kept as d changes)
        self.orbit_u = np.zeros(self.base_u.shape)
        self.commands = np.zeros((n, delay_steps + 1))  # [0]: leaves the delay line next; [-1]: the last command
        self.applied = np.zeros(n)  # the lag's output at the current step start (own model; 0 at rest)
        self.previous: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (x, phase, reference)
        self.qps = [d.qp.spawn() for d in designs]
        self.warm: list[tuple[np.ndarray, np.ndarray] | None] = [None] * n  # None: the last step needed no QP
        self.failures = np.zeros(n, dtype=np.int64)
        self.shared_times: list[tuple[float, float]] = []  # per step: (wall, CPU) s of the batch's closed-form part
        self.osqp_times: list[list[tuple[int, float, float]]] = [[] for _ in range(n)]  # (step, wall, CPU) per OSQP call

    def solve_time_stats(self, i: int) -> dict[str, float]:
        """Episode i's per-step QP time: the closed-form part (the batch's, shared equally) plus its OSQP
        update + solve where one ran; wall clock and this thread's CPU time, s. With OSQP call counts."""
        steps = len(self.shared_times)
        if steps == 0:
            nan = math.nan
            return {"median": nan, "p99": nan, "cpu_median": nan, "cpu_p99": nan, "steps": 0, "osqp_calls": 0,
                    "osqp_fraction": nan, "osqp_cpu_median": nan, "osqp_cpu_p99": nan, "failures": 0}
        shared = np.asarray(self.shared_times) / self.n
        wall, cpu = shared[:, 0].copy(), shared[:, 1].copy()
        calls = np.asarray(self.osqp_times[i]).reshape(-1, 3)
        at = calls[:, 0].astype(int)
        wall[at] += calls[:, 1]
        cpu[at] += calls[:, 2]
        osqp_cpu = calls[:, 2]
        return {"median": float(np.median(wall)), "p99": float(np.percentile(wall, 99)),
                "cpu_median": float(np.median(cpu)), "cpu_p99": float(np.percentile(cpu, 99)), "steps": steps,
                "osqp_calls": int(len(calls)), "osqp_fraction": len(calls) / steps,
                "osqp_cpu_median": float(np.median(osqp_cpu)) if len(calls) else math.nan,
                "osqp_cpu_p99": float(np.percentile(osqp_cpu, 99)) if len(calls) else math.nan,
                "failures": int(self.failures[i])}


class MPCBatch(BatchPolicy):
    """N episodes of one MPC design stepped as arrays (`ModelPredictiveController._step`); OSQP runs
    per episode, with its own solvers and warm start, only where the unconstrained optimum is infeasible."""

    def __init__(self, controller: "ModelPredictiveController", n: int):
        self.controller, self.n = controller, checked_batch_size(n)
        self.observes = controller.observes
        self._episodes: _Episodes | None = None

    def reset(self, env=None) -> None:
        """Every episode starts; the oracle reads each vehicle's true plant and disturbance from the vector env."""
        c = self.controller
        if env is None:
            if c.knows_truth:
                raise ValueError(f"controller {c.name!r} designs each episode on its vehicle's true plant: "
                                 "call reset(vector_env) with the vector env the batch runs on")
            designs = [c.nominal_design] * self.n
        else:
            c.check_env(env)
            base = env.unwrapped
            if base.num_envs != self.n:
                raise ValueError(f"a batch of {self.n} episodes cannot run on a vector env of num_envs={base.num_envs}")
            designs = [c._episode_design(base.true_plants[i], base.true_disturbances[i]) for i in range(self.n)]
        self._episodes = _Episodes(designs, c.delay_steps)

    def act(self, observations) -> np.ndarray:
        obs = self.checked_observations(observations)
        if self._episodes is None:
            self.reset()
        return self.controller._step(self._episodes, obs).astype(np.float32)

    def solve_time_stats(self) -> list[dict[str, float]]:
        """`ModelPredictiveController.solve_time_stats` of every episode of the batch, in order."""
        if self._episodes is None:
            return []
        return [self._episodes.solve_time_stats(i) for i in range(self.n)]
