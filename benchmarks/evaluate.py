"""One evaluator for every policy: run an episode, keep its trajectory, score it."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .atomic import atomic_path

STEADY_WINDOW_S = 20.0  # the last 20 s of an episode count as steady state
SETTLE_FLOOR = {"dive": 0.02, "yaw": math.radians(0.25)}  # band floor (m, rad) for small set points


@dataclass
class Trajectory:
    """Arrays over the steps of one episode (index 0: after reset)."""

    t: np.ndarray
    output: np.ndarray
    reference: np.ndarray
    error: np.ndarray
    beta: np.ndarray  # bias angle applied during the step that ends at t (0 at t = 0)
    state: np.ndarray  # (steps, n_state)
    fin_force: np.ndarray
    fin_moment: np.ndarray
    episode_return: float
    terminated: bool
    target: float
    fin_scale: Any

    def save(self, path: str) -> None:
        """Atomic .npz with every array field."""
        arrays = {f.name: np.asarray(getattr(self, f.name)) for f in fields(self) if f.name != "fin_scale"}
        arrays["fin_scale"] = np.asarray(self.fin_scale, dtype=float)
        with atomic_path(path) as tmp:
            np.savez_compressed(tmp, **arrays)


def run_episode(env, policy, seed: int, options: dict | None = None) -> Trajectory:
    """Roll out `policy` (anything with reset() and act(obs)) on `env` until the episode ends.

    A policy with `check_env(env)` (every `baselines.Controller`) is checked against `env` first.
    """
    if hasattr(policy, "check_env"):
        policy.check_env(env)
    obs, info = env.reset(seed=seed, options=options)
    policy.reset()
    base = env.unwrapped
    out = base.spec_plane.output_index
    rows = [(info["time"], float(base.state[out]), info["reference"], info["tracking_error"], 0.0, info["fin_force"], info["fin_moment"])]
    states = [base.state]
    total, terminated = 0.0, False
    while True:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        total += reward
        rows.append((info["time"], float(base.state[out]), info["reference"],
                     info["tracking_error"], info["bias_angle"], info["fin_force"], info["fin_moment"]))
        states.append(base.state)
        if terminated or truncated:
            break
    t, y, ref, err, beta, force, moment = (np.asarray(c) for c in zip(*rows))
    return Trajectory(t, y, ref, err, beta, np.asarray(states), force, moment, float(total), bool(terminated),
                      float(base.target), info["fin_scale"])


def settling_time(traj: Trajectory, band: float) -> float:
    """First time after which |output - target| stays within `band` to the end (nan if never)."""
    outside = np.abs(traj.output - traj.target) > band
    if outside[-1]:
        return float("nan")
    idx = np.nonzero(outside)[0]
    return float(traj.t[idx[-1] + 1]) if idx.size else 0.0


def episode_metrics(traj: Trajectory, plane: str, control_period: float, episode_duration: float) -> dict[str, float]:
    steady = traj.t >= episode_duration - STEADY_WINDOW_S
    complete = not traj.terminated and traj.t[-1] >= episode_duration - 1e-9
    e = traj.error
    floor = SETTLE_FLOOR[plane]
    sign = math.copysign(1.0, traj.target) if traj.target != 0 else 1.0
    overshoot = float(max(np.max((traj.output - traj.target) * sign), 0.0) / max(abs(traj.target), floor) * 100)
    settle_5 = settling_time(traj, max(0.05 * abs(traj.target), floor))
    return {
        "return": traj.episode_return,
        "rms_error": float(np.sqrt(np.mean(e**2))),
        "rms_error_steady": float(np.sqrt(np.mean(e[steady] ** 2))) if complete else float("nan"),
        "max_abs_error_steady": float(np.max(np.abs(e[steady]))) if complete else float("nan"),
        "settling_time_2pct": settling_time(traj, max(0.02 * abs(traj.target), floor)) if complete else float("nan"),
        "overshoot_pct": overshoot,
        "max_abs_beta": float(np.max(np.abs(traj.beta))),
        "integral_beta_sq": float(np.sum(traj.beta[1:] ** 2) * control_period),
        "failed": float(traj.terminated),
        # reached the set point within 5 % (or the floor) and stayed there for the last 10 s or more
        "reached_5pct": float(complete and settle_5 <= episode_duration - 10.0),
    }
