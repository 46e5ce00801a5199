"""RL Zoo (rl_zoo3, SB3's standard trainer) on the shipped hyperparameter files, on a tiny budget."""

import os
import re
import subprocess
import sys

import pytest
import yaml

pytest.importorskip("rl_zoo3")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ZOO = os.path.join(ROOT, "agents", "zoo")
RL_IDS = ("BAUVDiveRL-v0", "BAUVYawRL-v0", "BAUVDiveRealisticRL-v0", "BAUVYawRealisticRL-v0", "BAUVDiveFinPeriodRL-v0")


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_hyperparameter_files_cover_every_rl_id_with_valid_keys(algo):
    """Every RL id has an entry, and every key is an argument of the algorithm or one the Zoo reads."""
    import inspect

    from agents.loader import algorithm_class

    with open(os.path.join(ZOO, f"{algo}.yml")) as fh:
        config = yaml.safe_load(fh)
    assert set(config) == set(RL_IDS)
    accepted = set(inspect.signature(algorithm_class(algo).__init__).parameters)
    zoo_keys = {"n_envs", "n_timesteps", "normalize", "env_wrapper", "frame_stack", "callback", "policy"}
    for env_id, params in config.items():
        assert params["policy"] == "MlpPolicy" and params["n_timesteps"] >= 1e5
        assert set(params) <= accepted | zoo_keys, (env_id, set(params) - accepted - zoo_keys)


@pytest.mark.slow
def test_zoo_trains_from_the_shipped_file_and_agents_evaluate_scores_its_model(tmp_path, capsys):
    """The documented command, with the budget and rollout shrunk on the command line: it trains,
    saves `<log>/ppo/BAUVDiveRL-v0_1/BAUVDiveRL-v0.zip` with the Zoo's args.yml, and
    agents.evaluate reads the env id and env kwargs from that record."""
    logs = tmp_path / "logs"
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "BAUVDiveRL-v0", "--gym-packages", "bauv_gym",
           "--conf-file", os.path.join(ZOO, "ppo.yml"), "-n", "256", "--seed", "3", "--device", "cpu",
           "--eval-freq", "-1", "--log-interval", "-1", "-f", str(logs), "--hyperparams", "n_envs:2", "n_steps:64",
           "batch_size:64", "n_epochs:1", "--env-kwargs", "episode_duration:2.0"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": ROOT, "OMP_NUM_THREADS": "1",
                               "BAUV_GYM_DISABLE_JIT": "1"})  # the numpy path: no ~6 s compile for 256 steps
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    run = logs / "ppo" / "BAUVDiveRL-v0_1"
    model = run / "BAUVDiveRL-v0.zip"
    assert model.is_file()
    with open(run / "BAUVDiveRL-v0" / "config.yml") as fh:
        saved = dict(yaml.load(fh, Loader=yaml.UnsafeLoader))
    assert saved["n_envs"] == 2 and saved["n_steps"] == 64 and saved["policy"] == "MlpPolicy"

    from agents.evaluate import main
    from agents.loader import trained_env

    record = trained_env(str(model))
    assert (record.env_id, record.env_kwargs, record.algo) == ("BAUVDiveRL-v0", {"episode_duration": 2.0}, "ppo")
    assert main([str(model), "--episodes", "2"]) == 0
    lines = re.findall(r"^episode \d+: .*$", capsys.readouterr().out, re.M)
    assert len(lines) == 2
