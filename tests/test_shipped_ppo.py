"""benchmarks.compare's `ppo` row: agents/models/{dive,yaw}, agents.train's three stages over five training seeds
(agents/recipes/{dive,yaw}-seeds.json). Every seed's model, run as the benchmark runs it (agents.load_policy:
batched, float64 actor), acts through agents.train's agent view of the recipe's last stage (the RLConfig of
agents.train.make_agent_env; tests/test_staged_seeds.py shows the trials trained on that view bit for bit) and scores
the trial's own validation episodes as the trial did (its evaluation.json: agents.trial.evaluate_model, agents.load_policy
with model.predict, 20 nominal episodes at 8 Hz, seeds 500-519)."""

from __future__ import annotations

import dataclasses
import filecmp
import json
import math
import os
import warnings

import pytest

pytest.importorskip("stable_baselines3")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PLANES = {"dive": "BAUVDive-v0", "yaw": "BAUVYaw-v0"}


def _json(path: str) -> dict:
    with open(path) as fh:
        return json.load(fh)


def agent_view(recipe: str, env_id: str):
    """agents.train's RLConfig of the recipe's last stage (the view its seeds' last stage trained on)."""
    from agents.train import Args, make_agent_env

    stage = _json(os.path.join(ROOT, _json(os.path.join(ROOT, recipe))["from"]))["stages"][-1]["args"]
    env = make_agent_env(env_id, Args(**{k: tuple(v) if isinstance(v, list) else v for k, v in stage.items()}), 8.0)
    config = env.config
    env.close()
    return config


def replay_problems(folder: str, env_id: str, view, episodes: int | None = None, change: dict | None = None) -> list[str]:
    """How agents.load_policy's replay of each seed under `folder` differs from the trial's record (empty: none).
    `change`: RLConfig fields altered before the replay (the check must see them)."""
    import gymnasium as gym

    import bauv_gym  # noqa: F401
    from agents import load_policy
    from agents.seeds import seed_models, shipped_seed
    from bauv_gym.evaluation import episode_metrics, run_episodes

    problems = []
    models = seed_models(folder)
    shipped = shipped_seed(folder)
    if not filecmp.cmp(os.path.join(folder, "model.zip"), models[shipped], shallow=False):
        problems.append(f"model.zip is not seeds/seed{shipped}/model.zip")
    for seed, path in models.items():
        trial = _json(os.path.join(os.path.dirname(path), "trial.json"))
        record = _json(os.path.join(os.path.dirname(path), "evaluation.json"))
        policy = load_policy(path, gym.make(env_id, observation="state"), actor="numpy")
        if (policy.config, policy.n_stack) != (view, 1):
            problems.append(f"seed {seed}: view {policy.config}, {policy.n_stack} frames is not agents.train's {view}")
        if change:
            policy.config = dataclasses.replace(policy.config, **change)
        rows = record["episodes"][:episodes]
        kwargs = dict(observation="state", fin_uncertainty=record["fin_uncertainty"],
                      episode_duration=trial["spec"]["env_kwargs"]["episode_duration"])
        vector = gym.make_vec(env_id, num_envs=len(rows), **kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            trajectories = run_episodes(vector, policy.batch(len(rows)), [r["seed"] for r in rows], [None] * len(rows))
        base = gym.make(env_id, **kwargs).unwrapped
        for row, traj in zip(rows, trajectories):
            got = episode_metrics(traj, base.spec_plane.name, base.control_period, base.episode_duration)
            for name in ("return", "rms_error_steady", "reached_5pct", "failed"):
                want = row[name]
                same = (math.isnan(got[name]) and math.isnan(want)) or got[name] == pytest.approx(want, rel=1e-6, abs=1e-12)
                if not same:
                    problems.append(f"seed {seed}, episode {row['seed']}: {name} {got[name]!r}, the trial recorded {want!r}")
        vector.close()
    return problems


@pytest.mark.slow
@pytest.mark.parametrize("plane", sorted(PLANES))
def test_the_ppo_row_replays_each_seed_as_its_trial_validated_it(plane):
    folder = os.path.join(ROOT, "agents", "models", plane)
    view = agent_view(f"agents/recipes/{plane}-seeds.json", PLANES[plane])
    assert (view.repeat, view.observe_applied) == (4, False)
    assert sorted(_json(os.path.join(folder, "summary.json"))["rows"][0]["seeds"]) == [0, 1, 2, 3, 4]
    assert replay_problems(folder, PLANES[plane], view) == []


@pytest.mark.slow
@pytest.mark.parametrize("change", [{"repeat": 2}, {"bias_limit": 0.05}])
def test_the_replay_check_sees_another_view(change):
    """Half the action repeat or bias limit, on 2 episodes of each dive seed: the replay no longer scores as recorded."""
    folder = os.path.join(ROOT, "agents", "models", "dive")
    view = agent_view("agents/recipes/dive-seeds.json", PLANES["dive"])
    problems = replay_problems(folder, PLANES["dive"], view, episodes=2, change=change)
    assert len([p for p in problems if "return" in p]) >= 5, problems
