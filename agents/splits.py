"""Seed splits of the classical tuning and of the margins, and their batched scorer.

- validation (`VALIDATION_SEED + i`): what `benchmarks.tune_classical` scores designs on;
- margins (`MARGINS_SEED + i`): what `benchmarks.studies.margins` measures delay and noise margins on.

Both are disjoint from each other, from every comparison track's seeds (agents/tracks.py:
nominal, held-out, realistic) and from the agents' training and validation seeds
(`check_disjoint`). Episode i runs at fin frequency 6 Hz (i even) or 8 Hz (i odd), like the
realistic track; set point, fin scale and (on the realistic preset) every realism draw come from
the seed.
"""

from __future__ import annotations

from typing import NamedTuple

import gymnasium as gym
import numpy as np

import bauv_gym  # noqa: F401  (registration)
from bauv_gym.evaluation import episode_metrics, run_episodes

from . import tracks

VALIDATION_SEED = 930_000
MARGINS_SEED = 940_000
SPLIT_SIZE = 10_000  # seeds reserved for each split
FIN_FREQUENCIES = (6.0, 8.0)
TRACK_KWARGS = {"nominal": {}, "realistic": {"realism": "realistic"}}  # the tuning's two tracks
PLANES = {"dive": "BAUVDive-v0", "yaw": "BAUVYaw-v0"}


def split_seeds(base: int, start: int, count: int) -> list[int]:
    if start < 0 or start + count > SPLIT_SIZE:
        raise ValueError(f"episodes {start}..{start + count} leave the split's {SPLIT_SIZE} seeds")
    return [base + start + i for i in range(count)]


def check_disjoint(models_dir: str = "agents/models") -> None:
    """AssertionError unless both splits avoid each other, every track seed and every training seed."""
    reserved = tracks.training_seeds(models_dir)
    reserved |= set(range(tracks.NOMINAL_SEED, tracks.NOMINAL_SEED + len(tracks.FIXED_SCALES)))
    reserved |= set(range(tracks.NOMINAL_SEED + 100, tracks.NOMINAL_SEED + 100 + 1000))
    reserved |= {c.seed for c in tracks.held_out_cases(1000)} | {c.seed for c in tracks.realistic_cases(1000)}
    validation = set(range(VALIDATION_SEED, VALIDATION_SEED + SPLIT_SIZE))
    margins = set(range(MARGINS_SEED, MARGINS_SEED + SPLIT_SIZE))
    assert not validation & margins, "validation and margins splits overlap"
    for name, split in (("validation", validation), ("margins", margins)):
        clash = sorted(split & reserved)
        assert not clash, f"{name} seeds {clash[:5]} are used by a track, training or the agents' validation"


class Score(NamedTuple):
    """Means over episodes of the benchmark's metrics."""

    mean_return: float
    reached: float  # fraction with reached_5pct
    failed: float  # fraction that left the safe envelope
    episodes: int


_VECTOR_ENVS: dict = {}
_ENVS: dict = {}


def _single_env(env_id: str, fin_frequency: float, kwargs: dict, observation: str = "state"):
    key = (env_id, fin_frequency, repr(sorted(kwargs.items())), observation)
    if key not in _ENVS:
        _ENVS[key] = gym.make(env_id, fin_frequency=fin_frequency, observation=observation, **kwargs)
    return _ENVS[key]


def _vector_env(env_id: str, fin_frequency: float, kwargs: dict, n: int, observation: str = "state"):
    key = (env_id, fin_frequency, repr(sorted(kwargs.items())), n, observation)
    if key not in _VECTOR_ENVS:
        _VECTOR_ENVS[key] = gym.make_vec(env_id, num_envs=n, fin_frequency=fin_frequency, observation=observation, **kwargs)
    return _VECTOR_ENVS[key]


class _Designs:
    """Several designs' batches side by side on one vector env: episodes [i S, (i + 1) S) are design i's."""

    def __init__(self, policies: list, size: int):
        self.size = size
        self.members = [policy.batch(size) for policy in policies]

    def reset(self, env=None) -> None:
        for member in self.members:
            member.reset()

    def act(self, observations: np.ndarray) -> np.ndarray:
        s = self.size
        return np.concatenate([member.act(observations[i * s:(i + 1) * s]) for i, member in enumerate(self.members)])


def evaluate_many(makers: list, env_id: str, seeds: list[int], base: int, env_kwargs: dict,
                  observation: str = "state") -> list[list[dict] | None]:
    """Per-episode metrics on `seeds` of each policy `maker(env)` builds (designed per fin frequency),
    all run at once on one vector env per fin frequency (`observation`: the env's observation mode,
    the controllers' own); None for a maker that raises ValueError (an invalid or unstable design).
    Each episode runs exactly as it would alone."""
    results: list[list[dict] | None] = [[] for _ in makers]
    for j, f in enumerate(FIN_FREQUENCIES):
        group = [s for s in seeds if (s - base) % len(FIN_FREQUENCIES) == j]
        if not group:
            continue
        env = _single_env(env_id, f, env_kwargs, observation)
        built = {}
        for i, maker in enumerate(makers):
            if results[i] is None:
                continue
            try:
                built[i] = maker(env)
            except ValueError:
                results[i] = None
        if not built:
            continue
        template = env.unwrapped
        trajectories = run_episodes(_vector_env(env_id, f, env_kwargs, len(built) * len(group), observation),
                                    _Designs(list(built.values()), len(group)), group * len(built))
        for position, i in enumerate(built):
            for traj in trajectories[position * len(group):(position + 1) * len(group)]:
                results[i].append(episode_metrics(traj, template.spec_plane.name, template.control_period,
                                                  template.episode_duration))
    return results


def evaluate(make_policy, env_id: str, seeds: list[int], base: int, env_kwargs: dict,
             observation: str = "state") -> list[dict] | None:
    """`evaluate_many` of one policy."""
    return evaluate_many([make_policy], env_id, seeds, base, env_kwargs, observation)[0]


def score(rows: list[dict]) -> Score:
    return Score(float(np.mean([r["return"] for r in rows])), float(np.mean([r["reached_5pct"] for r in rows])),
                 float(np.mean([r["failed"] for r in rows])), len(rows))
