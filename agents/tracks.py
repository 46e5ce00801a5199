"""The comparison's three tracks: which episodes every policy runs (cases, seeds, draws).

- nominal: the conditions PPO was trained on (fin 6 and 8 Hz, fin scale U[0.75, 1.25], start at
  rest, ideal actuator and sensors): fin scales 0.75 / 1.0 / 1.25 at a fixed set point and `draws`
  random draws per fin frequency. The first 20 draws are the pre-v2 benchmark's, so its table stays
  comparable.
- held-out: conditions no agent trains on, fixed here (`HELD_OUT_CONDITIONS`); everything not named
  by a condition is drawn by the env from the seed (set point, fin scale U[0.75, 1.25]) at 8 Hz.
  Model-based baselines are designed for the env they run on (its nominal fin set and frequency:
  their design procedure); PPO is trained at 6 and 8 Hz on fin set sec3.3 and must generalise.
- realistic: `realism="realistic"` (actuator delay, rate limit and lag, sensor noise and bias,
  disturbances, start-state ranges; bauv_gym/realism.py), all draws from the seed, fin 6 and 8 Hz.

Held-out and realistic seeds are disjoint from every seed used to train or validate the shipped
agents (`training_seeds`, asserted by `check_seeds`) and from the nominal track's.
"""

from __future__ import annotations

import glob
import json
import math
import os
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

TRACKS = ("nominal", "held-out", "realistic")
ENV_IDS = ("BAUVDive-v0", "BAUVYaw-v0")
PLANE = {"BAUVDive-v0": "dive", "BAUVYaw-v0": "yaw"}
FIXED_TARGETS = {"BAUVDive-v0": 2.0, "BAUVYaw-v0": math.radians(25.0)}  # sec. 6.4 depth, sec. 3.3/5.3 heading
FIXED_SCALES = (0.75, 1.0, 1.25)
NOMINAL_SEED = 2009  # fixed cases seed + i, draws seed + 100 + i (as before v2)
HELD_OUT_SEED = 900_000  # condition c, episode i: HELD_OUT_SEED + 1000 c + i (12 conditions: below REALISTIC_SEED)
REALISTIC_SEED = 920_000  # episode i: REALISTIC_SEED + i
HELD_OUT_FIN_FREQUENCY = 8.0  # Hz, for the conditions that do not name one
REALISTIC_FIN_FREQUENCIES = (6.0, 8.0)
AGENT_VALIDATION_SEEDS = range(500, 520)  # agents/README.md: agents.evaluate --episodes 20 --seed 500
EVAL_ENV_SEED_OFFSET = 10_000  # agents/train.py: eval_env.seed(args.seed + 10_000)

# set points of the held-out track: the edges of the env's target range, and small ones
EDGE_TARGETS = {"BAUVDive-v0": 3.0, "BAUVYaw-v0": math.radians(45.0)}
SMALL_TARGETS = {"BAUVDive-v0": 0.1, "BAUVYaw-v0": math.radians(1.0)}
# start offsets: (state index, value); dive state (w, q, z, theta), yaw state (v, r, psi, X, Y)
START_OFFSETS = {
    "BAUVDive-v0": (("start depth 0.5 m", 2, 0.5), ("start pitch 5 deg", 3, math.radians(5.0))),
    "BAUVYaw-v0": (("start heading 5 deg", 2, math.radians(5.0)), ("start yaw rate 0.1 rad/s", 1, 0.1)),
}
N_STATE = {"BAUVDive-v0": 4, "BAUVYaw-v0": 5}


@dataclass(frozen=True)
class Case:
    """One episode's settings; every policy runs every case of its plane."""

    track: str
    env_id: str
    fin_frequency: float
    name: str  # the condition
    seed: int
    options: tuple[tuple[str, Any], ...] = ()  # reset options (hashable: tuples for arrays)
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    keep: bool = False  # keep its trajectory for the figures

    def reset_options(self) -> dict | None:
        return {k: (np.asarray(v, dtype=float) if isinstance(v, tuple) else v) for k, v in self.options} or None


def _frozen(kwargs: dict | None) -> tuple[tuple[str, Any], ...]:
    return tuple(sorted((kwargs or {}).items()))


def nominal_cases(draws: int, frequencies: tuple[float, ...], seed: int = NOMINAL_SEED,
                  env_kwargs: dict | None = None) -> list[Case]:
    extra, cases = _frozen(env_kwargs), []
    for env_id in ENV_IDS:
        for f in frequencies:
            for i, scale in enumerate(FIXED_SCALES):
                cases.append(Case("nominal", env_id, f, f"scale {scale}", seed + i,
                                  (("target", FIXED_TARGETS[env_id]), ("fin_scale", scale)), extra,
                                  keep=(f == max(frequencies) and scale == 1.0)))
            for i in range(draws):
                cases.append(Case("nominal", env_id, f, f"draw {i}", seed + 100 + i, (), extra))
    return cases


def _sign(i: int) -> float:
    return 1.0 if i % 2 == 0 else -1.0


def _start(env_id: str, index: int, value: float) -> Callable[[int, int], dict]:
    def options(i: int, seed: int) -> dict:
        x0 = [0.0] * N_STATE[env_id]
        x0[index] = _sign(i) * value
        return {"initial_state": tuple(x0)}
    return options


def _per_coefficient_extremes(i: int, seed: int) -> dict:
    """Each of the 36 fin coefficients scaled by 0.75 or 1.25 (fair coin per coefficient, from the seed)."""
    coin = np.random.default_rng(seed).random((9, 4)) < 0.5
    return {"fin_scale": tuple(map(tuple, np.where(coin, 0.75, 1.25)))}


def held_out_conditions(env_id: str) -> list[tuple[str, float, Callable[[int, int], dict], dict]]:
    """(name, fin frequency, reset options of episode i with seed s, env kwargs), fixed in code."""
    none: Callable[[int, int], dict] = lambda i, s: {}  # noqa: E731
    edge, small = EDGE_TARGETS[env_id], SMALL_TARGETS[env_id]
    f0 = HELD_OUT_FIN_FREQUENCY
    conditions = [(f"fin {f:g} Hz", f, none, {}) for f in (5.0, 7.0, 10.0)]
    conditions += [(f"fin scale {c}", f0, (lambda i, s, c=c: {"fin_scale": c}), {}) for c in (0.6, 1.4)]
    conditions.append(("per-coefficient 0.75/1.25", f0, _per_coefficient_extremes, {}))
    conditions += [(name, f0, _start(env_id, index, value), {}) for name, index, value in START_OFFSETS[env_id]]
    conditions.append(("set point +-edge", f0, lambda i, s: {"target": _sign(i) * edge}, {}))
    conditions.append(("set point +-small", f0, lambda i, s: {"target": _sign(i) * small}, {}))
    conditions.append(("fin set sec6.4", f0, none, {"fin_set": "sec6.4"}))
    return conditions


def held_out_cases(per_condition: int, env_kwargs: dict | None = None) -> list[Case]:
    cases = []
    for env_id in ENV_IDS:
        for c, (name, f, options, kwargs) in enumerate(held_out_conditions(env_id)):
            for i in range(per_condition):
                seed = HELD_OUT_SEED + 1000 * c + i
                cases.append(Case("held-out", env_id, f, name, seed, _frozen(options(i, seed)),
                                  _frozen({**(env_kwargs or {}), **kwargs}), keep=(i == 0 and name.startswith("start"))))
    return cases


def realistic_cases(episodes: int, env_kwargs: dict | None = None) -> list[Case]:
    extra = _frozen({**(env_kwargs or {}), "realism": "realistic"})
    cases = []
    for env_id in ENV_IDS:
        for i in range(episodes):
            f = REALISTIC_FIN_FREQUENCIES[i % len(REALISTIC_FIN_FREQUENCIES)]
            cases.append(Case("realistic", env_id, f, f"draw {i}", REALISTIC_SEED + i, (), extra,
                              keep=(i == 1)))  # i = 1: the first 8 Hz draw
    return cases


def training_seeds(models_dir: str = "agents/models") -> set[int]:
    """Every reset seed that training or validation of the shipped agents used.

    agents/train.py seeds training env i with `seed + i` (SB3 VecEnv.seed) and the evaluation env
    with `seed + 10_000`; later resets continue each env's generator. Read from every train.json
    (final and staged) and agents.tune trial.json (vehicle i: `seed + i`) under `models_dir`, plus
    the validation seeds of agents/README.md.
    """
    seeds = set(AGENT_VALIDATION_SEEDS)
    for path in glob.glob(os.path.join(models_dir, "**", "*.json"), recursive=True):
        with open(path) as fh:
            record = json.load(fh)
        args = record.get("args") or record.get("spec", {})  # agents.train's train.json; agents.tune's trial.json
        if "seed" in args:
            s, n = int(args["seed"]), int(args.get("n_envs", 1))
            seeds.update(range(s, s + n))
            seeds.add(s + EVAL_ENV_SEED_OFFSET)
    return seeds


def check_seeds(cases: list[Case], models_dir: str = "agents/models", nominal_seed: int = NOMINAL_SEED,
                nominal_draws: int = 1000) -> None:
    """AssertionError unless held-out and realistic seeds avoid training, validation and nominal seeds."""
    reserved = training_seeds(models_dir)
    reserved |= set(range(nominal_seed, nominal_seed + len(FIXED_SCALES)))
    reserved |= set(range(nominal_seed + 100, nominal_seed + 100 + nominal_draws))
    clash = sorted({c.seed for c in cases if c.track != "nominal"} & reserved)
    assert not clash, f"held-out / realistic seeds {clash[:5]} were used in training, validation or the nominal track"
    held_out, realistic = ({c.seed for c in cases if c.track == t} for t in ("held-out", "realistic"))
    assert not held_out & realistic, f"held-out and realistic tracks share seeds {sorted(held_out & realistic)[:5]}"
