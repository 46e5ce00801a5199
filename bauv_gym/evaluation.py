"""One evaluator for every policy: run an episode, keep its trajectory, score it, summarise many.

Used by `agents` (PPO evaluation), `baselines` (the sec. 6.4 report) and `benchmarks` (compare,
reproduce). Two drivers give the same `Trajectory`: `run_episode` (a single env; anything with
`reset()` and `act(obs)`, a policy with `check_env(env)` is checked against the env first) and
`run_episodes` (N episodes at once on the native vector env, with the policy's `batch(N)`: every
`baselines.Controller`); the metrics below take either (tests/test_batched_evaluation.py).

Per-episode metrics: `episode_metrics` (tracking, settling, overshoot, effort; semantics pinned by
tests/test_evaluation.py) and `effort_metrics` (what the fin actually does: RMS bias angle and
its rate, the swing within a fin period, the 5th/95th percentiles). Over episodes: `summarize`
(mean and median with 95 % bootstrap CIs), `cvar_worst` and `wilson_interval` (failure rates).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, fields
from typing import Any, Callable, NamedTuple

import numpy as np

STEADY_WINDOW_S = 20.0  # the last 20 s of an episode count as steady state
SETTLE_FLOOR = {"dive": 0.02, "yaw": math.radians(0.25)}  # band floor (m, rad) for small set points


@dataclass
class Trajectory:
    """Arrays over the steps of one episode (index 0: after reset)."""

    t: np.ndarray
    output: np.ndarray  # the true output (state), not the noisy measurement
    reference: np.ndarray
    error: np.ndarray  # true tracking error, info["tracking_error"]
    beta: np.ndarray  # commanded bias angle (after clipping) of the step that ends at t (0 at t = 0)
    state: np.ndarray  # (steps, n_state)
    fin_force: np.ndarray
    fin_moment: np.ndarray
    episode_return: float
    terminated: bool
    target: float
    fin_scale: Any
    applied_beta: np.ndarray | None = None  # the fin's angle after the actuator model (None: = beta)
    # the env's settings that scoring needs (episode_metrics reads them; None: the caller gives them)
    plane: str | None = None
    control_period: float | None = None  # s
    episode_duration: float | None = None  # s

    @property
    def fin_angle(self) -> np.ndarray:
        """The bias angle the fin applied (the commanded one when the actuator is ideal)."""
        return self.beta if self.applied_beta is None else self.applied_beta

    def save(self, path: str) -> None:
        """.npz with every array field. Not atomic by itself: callers write into `agents.atomic` folders."""
        arrays = {f.name: np.asarray(getattr(self, f.name)) for f in fields(self)
                  if f.name != "fin_scale" and getattr(self, f.name) is not None}
        arrays["fin_scale"] = np.asarray(self.fin_scale, dtype=float)
        np.savez_compressed(path, **arrays)


def run_episode(env, policy, seed: int | None, options: dict | None = None) -> Trajectory:
    """Roll out `policy` (anything with reset() and act(obs)) on `env` until the episode ends."""
    if hasattr(policy, "check_env"):
        policy.check_env(env)
    obs, info = env.reset(seed=seed, options=options)
    policy.reset()
    base = env.unwrapped
    out = base.spec_plane.output_index
    rows = [(info["time"], float(base.state[out]), info["reference"], info["tracking_error"], 0.0,
             info.get("applied_bias_angle", 0.0), info["fin_force"], info["fin_moment"])]
    states = [base.state]
    total, terminated = 0.0, False
    while True:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        total += reward
        rows.append((info["time"], float(base.state[out]), info["reference"], info["tracking_error"],
                     info["bias_angle"], info.get("applied_bias_angle", info["bias_angle"]),
                     info["fin_force"], info["fin_moment"]))
        states.append(base.state)
        if terminated or truncated:
            break
    t, y, ref, err, beta, applied, force, moment = (np.asarray(c, dtype=float) for c in zip(*rows))
    return Trajectory(t, y, ref, err, beta, np.asarray(states), force, moment, float(total), bool(terminated),
                      float(base.target), info["fin_scale"], applied_beta=applied, **_settings(base))


def run_episodes(vector_env, policy, seeds: list[int], options: list[dict | None] | None = None) -> list[Trajectory]:
    """Roll out one episode per vehicle of the native vector env (`gym.make_vec`, num_envs = len(seeds)).

    Vehicle i is reset with `seeds[i]` and `options[i]` (the single env's reset options) and its
    episode is recorded until it ends, exactly as `run_episode` on a single env with the same seed
    and options records it. `policy` is a `Controller` (its `batch(N)` is used) or a batch policy."""
    base = vector_env.unwrapped
    n = base.num_envs
    options = [None] * n if options is None else list(options)
    if len(seeds) != n or len(options) != n:
        raise ValueError(f"{len(seeds)} seeds and {len(options)} options for a vector env of num_envs={n}; give one each")
    batch = policy.batch(n) if hasattr(policy, "batch") else policy
    obs, info = _reset_each(vector_env, seeds, options)
    batch.reset(vector_env)
    template = base.template
    steps = template.max_episode_steps + 1
    columns = ("time", "true_output", "reference", "tracking_error", "bias_angle", "applied_bias_angle", "fin_force", "fin_moment")
    record = {key: np.zeros((steps, n)) for key in columns}
    states = np.zeros((steps, n, len(template.spec_plane.state_names)))
    length = np.zeros(n, dtype=np.int64)  # rows recorded per vehicle
    running = np.ones(n, dtype=bool)
    total, terminated = np.zeros(n), np.zeros(n, dtype=bool)
    fin_scale = [info["fin_scale"][i] for i in range(n)]
    target = base.target

    def keep(info: dict, row: int) -> None:  # every vehicle's row; those past their episode's end are not read
        for key in columns:
            record[key][row] = info[key]
        states[row] = base.state

    keep(info, 0)
    record["bias_angle"][0] = 0.0
    length[:] = 1
    row = 0
    while running.any():
        obs, reward, term, trunc, info = vector_env.step(batch.act(obs)[:, None])
        row += 1
        keep(info, row)
        total[running] += reward[running]
        length[running] += 1
        ended = running & (term | trunc)
        terminated[ended] = term[ended]
        running &= ~ended
    return [Trajectory(record["time"][:k, i], record["true_output"][:k, i], record["reference"][:k, i],
                       record["tracking_error"][:k, i], record["bias_angle"][:k, i], states[:k, i],
                       record["fin_force"][:k, i], record["fin_moment"][:k, i], float(total[i]), bool(terminated[i]),
                       float(target[i]), fin_scale[i], applied_beta=record["applied_bias_angle"][:k, i], **_settings(template))
            for i, k in enumerate(length)]


def _settings(env) -> dict[str, Any]:
    """The Trajectory fields of the env's settings (a single raw env or the vector env's template); None where an env
    that runs the protocol does not carry one (episode_metrics then asks for it)."""
    plane = getattr(getattr(env, "spec_plane", None), "name", None)
    period, duration = getattr(env, "control_period", None), getattr(env, "episode_duration", None)
    return {"plane": plane, "control_period": None if period is None else float(period),
            "episode_duration": None if duration is None else float(duration)}


def _reset_each(vector_env, seeds: list[int], options: list[dict | None]):
    """Reset vehicle i with seeds[i] and options[i]: one reset per distinct options (a masked reset each)."""
    groups: dict[str, list[int]] = {}
    for i, opts in enumerate(options):
        key = repr(sorted((k, np.asarray(v).tolist()) for k, v in (opts or {}).items()))
        groups.setdefault(key, []).append(i)
    n = len(seeds)
    for indices in groups.values():
        mask = np.zeros(n, dtype=bool)
        mask[indices] = True
        shared = options[indices[0]]
        result = vector_env.reset(seed=list(seeds), options={**(shared or {}), "reset_mask": mask})
    return result


def settling_time(traj: Trajectory, band: float) -> float:
    """First time after which |output - target| stays within `band` to the end (nan if never)."""
    outside = np.abs(traj.output - traj.target) > band
    if outside[-1]:
        return float("nan")
    idx = np.nonzero(outside)[0]
    return float(traj.t[idx[-1] + 1]) if idx.size else 0.0


def is_complete(traj: Trajectory, episode_duration: float) -> bool:
    return not traj.terminated and traj.t[-1] >= episode_duration - 1e-9


def episode_metrics(traj: Trajectory, plane: str | None = None, control_period: float | None = None,
                    episode_duration: float | None = None) -> dict[str, float]:
    """The episode's metrics (module docstring). `plane`, `control_period` (s) and `episode_duration` (s) default to the
    trajectory's own (run_episode and run_episodes record them); a value given is used as given."""
    plane, control_period, episode_duration = (_setting(traj, name, value) for name, value in
                                               (("plane", plane), ("control_period", control_period),
                                                ("episode_duration", episode_duration)))
    steady = traj.t >= episode_duration - STEADY_WINDOW_S
    complete = is_complete(traj, episode_duration)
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


def _setting(traj: Trajectory, name: str, given: Any) -> Any:
    """`given` (the old call: it wins, e.g. a duration to score over), else the trajectory's record of it; ValueError when
    neither is known."""
    if given is not None:
        return given
    recorded = getattr(traj, name, None)
    if recorded is None:
        raise ValueError(f"{name} is not known: the trajectory does not record it (built by hand?); pass {name}=...")
    return recorded


def effort_metrics(traj: Trajectory, control_period: float, fin_frequency: float, episode_duration: float) -> dict[str, float]:
    """What the fin does (the applied angle, rad and rad/s), over every step taken.

    `beta_p2p_steady`: max - min of the angle within each whole fin period of the steady window,
    averaged over those periods (NaN for an episode that ended early), the swing that buys the k = 2
    regulator its precision. `rms_beta_rate`: RMS of the step-to-step change divided by T_c.
    """
    angle = traj.fin_angle
    taken = angle[1:] if angle.size > 1 else angle
    rate = np.diff(angle) / control_period
    p2p = float("nan")
    if is_complete(traj, episode_duration):
        per_period = int(round(1.0 / (fin_frequency * control_period)))
        steady = angle[traj.t > episode_duration - STEADY_WINDOW_S + 1e-9]
        whole = steady[: (steady.size // per_period) * per_period].reshape(-1, per_period) if per_period >= 1 else steady[:0]
        if whole.size:
            p2p = float(np.mean(whole.max(axis=1) - whole.min(axis=1)))
    return {
        "rms_beta": float(np.sqrt(np.mean(taken**2))),
        "rms_beta_rate": float(np.sqrt(np.mean(rate**2))) if rate.size else 0.0,
        "beta_p2p_steady": p2p,
        "beta_p5": float(np.percentile(taken, 5)),
        "beta_p95": float(np.percentile(taken, 95)),
    }


# ----- statistics over episodes -----
class Interval(NamedTuple):
    low: float
    high: float


class Summary(NamedTuple):
    """One metric over episodes: the finite values only (`n` of them)."""

    n: int
    mean: float
    mean_ci: Interval
    median: float
    median_ci: Interval


NAN_INTERVAL = Interval(float("nan"), float("nan"))


def bootstrap_ci(values, statistic: Callable[[np.ndarray], float] = np.mean, confidence: float = 0.95,
                 n_resamples: int = 2000, seed: int = 0, method: str = "BCa") -> Interval:
    """Two-sided BCa bootstrap interval (scipy.stats.bootstrap), percentile where BCa is undefined;
    `method="percentile"`: the percentile interval, the (100 -+ 100 `confidence`) / 2 percentiles of the
    resampled statistics (2.5 and 97.5 % exactly at 0.95: agents.validate's figures).

    A constant sample gives the point itself; fewer than 2 values give NaN.
    """
    from scipy import stats

    if method not in ("BCa", "percentile"):
        raise ValueError(f"method={method!r} is not valid; choose 'BCa' or 'percentile'")
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return NAN_INTERVAL
    if np.all(x == x[0]):
        return Interval(float(x[0]), float(x[0]))

    vectorized = statistic in (np.mean, np.median)  # these take axis=; others get one resample at a time
    if method == "percentile":
        res = stats.bootstrap((x,), statistic, vectorized=vectorized, n_resamples=n_resamples, method="percentile",
                              rng=np.random.default_rng(seed))
        low, high = np.percentile(res.bootstrap_distribution, [(100 - 100 * confidence) / 2, (100 + 100 * confidence) / 2])
        return Interval(float(low), float(high))
    for kind in ("BCa", "percentile"):  # BCa, falling back to percentile where BCa is undefined
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # BCa on a near-degenerate sample warns, then we fall back
            res = stats.bootstrap((x,), statistic, vectorized=vectorized, confidence_level=confidence,
                                  n_resamples=n_resamples, method=kind, rng=np.random.default_rng(seed))
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if math.isfinite(low) and math.isfinite(high):
            return Interval(low, high)
    return NAN_INTERVAL


def summarize(values, seed: int = 0, n_resamples: int = 2000) -> Summary:
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return Summary(0, float("nan"), NAN_INTERVAL, float("nan"), NAN_INTERVAL)
    return Summary(int(x.size), float(x.mean()), bootstrap_ci(x, np.mean, seed=seed, n_resamples=n_resamples),
                   float(np.median(x)), bootstrap_ci(x, np.median, seed=seed, n_resamples=n_resamples))


def cvar_worst(values, fraction: float = 0.1, higher_is_worse: bool = True) -> float:
    """Mean of the worst `fraction` of the finite values (at least one value): CVaR as safe-control-gym reports it."""
    x = np.sort(np.asarray(values, dtype=float)[np.isfinite(values)])
    if x.size == 0:
        return float("nan")
    k = max(1, math.ceil(fraction * x.size))
    return float(np.mean(x[-k:] if higher_is_worse else x[:k]))


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> Interval:
    """Wilson score interval for a binomial proportion (failure rate), scipy's; NaN for n = 0."""
    if n <= 0:
        return NAN_INTERVAL
    from scipy.stats import binomtest

    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return Interval(float(ci.low), float(ci.high))
