"""The saved models' actions and returns as recorded from the runners agents.load_policy replaced (tests/data/
policy_parity.json): the shipped models as benchmarks.compare ran them (float64 actor, alone and in a batch), as
agents.evaluate / agents.trial ran them (model.predict), and an agents.train run (its train.json view). The record
was written on one machine, so the replay is compared with a stated tolerance (the actors' matrix products go through
the BLAS, whose kernel the CPU picks, and torch's float32 initialisation may differ in the last bit): relative 1e-5 on
every return and on the first 24 bias angles, with the number of steps exact; a negative control shows a 1e-4 change
is caught.

Re-record only after a deliberate change of these numbers:

    python tests/test_policy_parity.py
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STORED = os.path.join(ROOT, "tests", "data", "policy_parity.json")
SHORT = {"episode_duration": 6.0}
SEED = 11
# (case name, model zip under agents/models, raw env id to run it on, actor)
SHIPPED = [
    ("dive", "dive/model.zip", "BAUVDive-v0", "numpy"),
    ("yaw", "yaw/model.zip", "BAUVYaw-v0", "numpy"),
    ("dive-rl", "dive-rl/model.zip", "BAUVDive-v0", "numpy"),
    ("yaw-rl", "yaw-rl/model.zip", "BAUVYaw-v0", "numpy"),
    ("yaw-rl-realistic nominal", "yaw-rl-realistic/model.zip", "BAUVYaw-v0", "numpy"),
    ("yaw-rl-realistic realistic", "yaw-rl-realistic/model.zip", "BAUVYawRealistic-v0", "numpy"),
    ("dive predict", "dive/model.zip", "BAUVDive-v0", "sb3"),
    ("yaw-rl-realistic predict", "yaw-rl-realistic/model.zip", "BAUVYawRealistic-v0", "sb3"),
]
BATCHED = ("dive-rl seed3 batch", "dive-rl/seeds/seed3/model.zip", "BAUVDive-v0", [5, 6, 7])


def _make(env_id: str):
    import gymnasium as gym

    import bauv_gym  # noqa: F401

    return gym.make(env_id, observation="state", **SHORT)


def _train_run(folder: str) -> str:
    """An untrained PPO of agents.train's agent view (fixed seed) with the train.json agents.train writes."""
    from stable_baselines3 import PPO

    from agents.train import Args, make_agent_env

    args = Args(episode_duration=2.0)
    path = os.path.join(folder, "model.zip")
    PPO("MlpPolicy", make_agent_env("BAUVDive-v0", args, 8.0), n_steps=32, batch_size=32, seed=0, device="cpu").save(path)
    with open(os.path.join(folder, "train.json"), "w") as fh:
        json.dump({"args": {"env_id": "BAUVDive-v0", "repeat": args.repeat, "bias_limit": args.bias_limit}}, fh)
    return path


def policy(path: str, env, actor: str):
    """The runner under test: agents.load_policy (the record was made with the runners it replaced)."""
    from agents import load_policy

    return load_policy(path, env, actor=actor)


def _betas(beta: np.ndarray) -> dict:
    """The first bias angles, readable, and a digest of every one (float64 bytes): bit for bit, in a small file."""
    beta = np.ascontiguousarray(beta, dtype=np.float64)
    return {"first": beta[:24].tolist(), "sha256": hashlib.sha256(beta.tobytes()).hexdigest(), "steps": int(beta.size)}


def _episode(path: str, env_id: str, actor: str) -> dict:
    from bauv_gym.evaluation import run_episode

    env = _make(env_id)
    traj = run_episode(env, policy(path, env, actor), seed=SEED)
    return {"return": traj.episode_return, "beta": _betas(traj.beta)}


def _batch(path: str, env_id: str, seeds: list[int]) -> dict:
    import gymnasium as gym

    from bauv_gym.evaluation import run_episodes

    vector = gym.make_vec(env_id, num_envs=len(seeds), observation="state", **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        trajectories = run_episodes(vector, policy(path, _make(env_id), "numpy"), seeds)
    return {"return": [t.episode_return for t in trajectories], "beta": [_betas(t.beta) for t in trajectories]}


def record(tmp: str) -> dict:
    out = {name: _episode(os.path.join(ROOT, "agents", "models", zip_), env_id, actor)
           for name, zip_, env_id, actor in SHIPPED}
    name, zip_, env_id, seeds = BATCHED
    out[name] = _batch(os.path.join(ROOT, "agents", "models", zip_), env_id, seeds)
    train = _train_run(tmp)
    out["agents.train run"] = _episode(train, "BAUVDive-v0", "numpy")
    out["agents.train run batch"] = _batch(train, "BAUVDive-v0", [2, 3])
    return out


@pytest.fixture(scope="module")
def stored() -> dict:
    with open(STORED) as fh:
        return json.load(fh)


@pytest.fixture(scope="module")
def replayed(tmp_path_factory) -> dict:
    return record(str(tmp_path_factory.mktemp("train_run")))


RTOL = 1e-5


def assert_as_recorded(replayed: dict, stored: dict) -> None:
    np.testing.assert_allclose(replayed["return"], stored["return"], rtol=RTOL)
    got = replayed["beta"] if isinstance(replayed["beta"], list) else [replayed["beta"]]
    want = stored["beta"] if isinstance(stored["beta"], list) else [stored["beta"]]
    assert [b["steps"] for b in got] == [b["steps"] for b in want]
    for g, w in zip(got, want):
        np.testing.assert_allclose(g["first"], w["first"], rtol=RTOL, atol=1e-12)


@pytest.mark.parametrize("name", [c[0] for c in SHIPPED] + [BATCHED[0], "agents.train run", "agents.train run batch"])
def test_actions_and_returns_as_recorded(name, stored, replayed):
    assert_as_recorded(replayed[name], stored[name])
    betas = stored[name]["beta"] if isinstance(stored[name]["beta"], list) else [stored[name]["beta"]]
    assert all(np.any(np.asarray(b["first"]) != 0.0) for b in betas)  # the record is of models that act


def test_negative_control_a_1e4_change_is_caught(stored):
    record = stored["dive"]
    moved = {"return": record["return"] * (1.0 + 1e-4), "beta": record["beta"]}
    with pytest.raises(AssertionError):
        assert_as_recorded(moved, record)
    first = np.asarray(record["beta"]["first"])
    moved = {"return": record["return"], "beta": dict(record["beta"], first=list(first * (1.0 + 1e-4)))}
    with pytest.raises(AssertionError):
        assert_as_recorded(moved, record)


if __name__ == "__main__":
    import sys
    import tempfile

    sys.path.insert(0, ROOT)
    os.chdir(ROOT)
    with tempfile.TemporaryDirectory() as tmp:
        data = record(tmp)
    with open(STORED, "w") as fh:
        json.dump(data, fh)
    print(f"wrote {STORED}")
