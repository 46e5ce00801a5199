"""agents.tune: a 2-trial sweep on a local Ray instance end to end (tiny budgets), and the seed aggregation."""

import builtins
import json
import re

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

TINY = ["--env-id", "BAUVYawRL-v0", "--algo", "ppo", "--total-timesteps", "128", "--n-envs", "2",
        "--set", "n_steps=32", "batch_size=32", "n_epochs=1", "--env-kwargs", "episode_duration=2.0",
        "--eval-episodes", "2", "--eval-seed", "500"]


@pytest.mark.slow
def test_two_seed_sweep_on_local_ray_writes_models_curves_evaluations_and_summary(tmp_path, capsys):
    pytest.importorskip("ray")
    from agents.evaluate import main as evaluate
    from agents.tune import main

    out = tmp_path / "sweep"
    assert main([*TINY, "--seeds", "0", "1", "--num-cpus", "1", "--object-store-mb", "80", "--out", str(out)]) == 0
    capsys.readouterr()
    trials = {}
    for seed in (0, 1):
        folder = out / "BAUVYawRL-v0" / "ppo" / "batch_size=32,n_epochs=1,n_steps=32" / f"seed{seed}"
        record = json.loads((folder / "trial.json").read_text())
        assert record["spec"]["seed"] == seed and record["timesteps"] >= 128 and record["wall_time_s"] > 0
        assert record["spec"]["hyperparams"] == {"n_steps": 32, "batch_size": 32, "n_epochs": 1}
        assert str(tmp_path) not in (folder / "trial.json").read_text()  # no absolute paths in the record
        points = json.loads((folder / "curve.json").read_text())["points"]
        assert points[-1]["timesteps"] == record["timesteps"]
        assert (folder / "curve.png").stat().st_size > 1000
        evaluation = json.loads((folder / "evaluation.json").read_text())
        assert evaluation["seeds"] == [500, 501] and evaluation["fin_uncertainty"] == 0.0
        # agents.evaluate reads the trial's record and scores the same episodes the trial reported
        assert evaluate([str(folder / "model.zip"), "--episodes", "2", "--seed", "500", "--fin-uncertainty", "0"]) == 0
        printed = [float(x) for x in re.findall(r"^episode \d+: .*?return (\S+),", capsys.readouterr().out, re.M)]
        assert printed == pytest.approx([e["return"] for e in evaluation["episodes"]], rel=1e-3)
        trials[seed] = evaluation["summary"]["return"]
    assert trials[0] != trials[1]  # two seeds, two different agents

    summary = json.loads((out / "summary.json").read_text())["rows"]
    assert len(summary) == 1
    row = summary[0]
    assert row["seeds"] == [0, 1] and row["return_per_seed"] == pytest.approx([trials[0], trials[1]])
    # two seeds: the IQM keeps both (trim_mean(0.25) drops int(0.5) = 0 of them), so it is their mean
    assert row["return"]["iqm"] == pytest.approx(np.mean([trials[0], trials[1]]))
    assert min(trials.values()) <= row["return"]["low"] <= row["return"]["iqm"] <= row["return"]["high"] <= max(trials.values())
    assert row["median_seed"] == min(trials, key=trials.get)  # the lower middle one of two
    assert "IQM over training seeds" in (out / "summary.md").read_text()


def test_bad_settings_are_argument_errors_before_ray_starts(tmp_path, capsys):
    from agents.tune import main

    cases = [
        (["--set", "learning_rat=1e-3"], "unknown hyperparameter"),
        (["--grid", "gamma"], "is not name=value1,value2"),
        (["--grid", "gamma=0.9", "--set", "gamma=0.99"], "each hyperparameter may be given once"),
        (["--seeds", "1", "1"], "each seed once"),
        (["--env-id", "CartPole-v1"], "is not a BAUV id"),
        (["--env-kwargs", "repeat=0"], "repeat=0 is not valid"),
    ]
    for extra, message in cases:
        with pytest.raises(SystemExit) as exit_info:
            main([*TINY, *extra, "--out", str(tmp_path / "x")])
        assert exit_info.value.code == 2
        assert message in capsys.readouterr().err, extra
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("with_rliable", [True, False])
def test_iqm_and_its_bootstrap_interval(monkeypatch, with_rliable):
    from agents.aggregate import iqm_interval, median_seed

    scores = [8.0, 1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 4.0, 100.0]  # 9 seeds: trim_mean(0.25) drops 2 from each end
    if with_rliable:
        pytest.importorskip("rliable")
    else:  # no hand-written fallback: the error names the extra to install
        real_import = builtins.__import__

        def no_rliable(name, *args, **kwargs):
            if name.startswith("rliable"):
                raise ImportError(name)
            return real_import(name, *args, **kwargs)

        monkeypatch.setattr(builtins, "__import__", no_rliable)
        with pytest.raises(ImportError, match=r"scale extra: pip install \"\.\[scale\]\""):
            iqm_interval(scores, reps=500)
        return
    est = iqm_interval(scores, reps=500)
    assert est.iqm == pytest.approx(np.mean([3.0, 4.0, 5.0, 6.0, 7.0]))  # the outlier does not move it
    assert est.low < est.iqm < est.high < 100.0 and est.n_seeds == 9
    assert est.method.startswith("rliable") == with_rliable
    assert iqm_interval(scores, reps=500) == est  # a fixed bootstrap seed
    assert median_seed({0: 3.0, 1: 1.0, 2: 2.0, 3: 9.0}) == 2
    with pytest.raises(ValueError, match="one finite score per seed"):
        iqm_interval([1.0, float("nan")])


def test_one_sac_trial_without_ray(tmp_path):
    """agents.trial on its own (what each Ray trial runs), off-policy on 2 vehicles: its evaluation
    is the raw env's, episode for episode, under agents.load_policy (model.predict)."""
    from agents import load_policy
    from agents.loader import TrainedEnv, make_eval_env
    from agents.trial import TrialSpec, load_trial, run_trial
    from bauv_gym.evaluation import run_episode

    spec = TrialSpec(env_id="BAUVDiveRL-v0", algo="sac", seed=4, total_timesteps=64, n_envs=2,
                     hyperparams={"learning_starts": 16, "batch_size": 16}, env_kwargs={"episode_duration": 2.0},
                     eval_episodes=2, eval_seed=510)
    summary = run_trial(spec, str(tmp_path / "trial"))
    record = load_trial(str(tmp_path / "trial"))
    assert record["algo"] == "sac" and record["timesteps"] >= 64 and record["spec"]["hyperparams"]["batch_size"] == 16
    raw, _ = make_eval_env(TrainedEnv("BAUVDiveRL-v0", {"episode_duration": 2.0}), fin_uncertainty=0.0)
    policy = load_policy(str(tmp_path / "trial" / "model.zip"), raw, actor="sb3")
    returns = [run_episode(raw, policy, seed=s).episode_return for s in (510, 511)]
    assert [e["return"] for e in record["evaluation"]["episodes"]] == pytest.approx(returns, rel=1e-12)
    assert summary["return"] == pytest.approx(np.mean(returns))
