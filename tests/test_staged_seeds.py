"""The staged multi-seed recipes (agents/recipes/{dive,yaw}-seeds.json): agents.train's stages as agents.tune runs on the
RL ids with the same agent view, reward normalisation in agents.trial, and the `tune_stages` runner on a tiny budget."""

import dataclasses
import json
import os
import pickle
import shutil

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SEED_RECIPES = {"dive": "agents/recipes/dive-seeds.json", "yaw": "agents/recipes/yaw-seeds.json"}
NO_JIT = "BAUV_GYM_DISABLE_JIT"  # a fresh process per Ray trial: skip numba's build (tests/test_recipe.py)


def _stages(name):
    with open(os.path.join(ROOT, "agents", "recipes", f"{name}.json")) as fh:
        return [stage["args"] for stage in json.load(fh)["stages"]]


def _spec(stage_args, tmp_path, seeds=(0,)):
    """The agents.tune trial spec of one agents.train stage (its first seed's)."""
    from agents.recipe import tune_stage_argv
    from agents.tune import parse_args

    args, specs = parse_args([*tune_stage_argv(stage_args, list(seeds)), "--out", str(tmp_path / "tune")])
    return args, specs


@pytest.mark.parametrize("name", sorted(SEED_RECIPES))
def test_seed_recipes_are_the_staged_recipes_over_five_seeds(name, tmp_path):
    """Every stage of <name>-seeds.json is agents.tune on the RL id with the stage's settings and budget of <name>.json,
    seeds 0-4 on one CPU, rewards normalised; the PPO it builds has the stage's hyperparameters."""
    from agents.realistic import training_env
    from agents.recipe import load_recipe, tune_stage_argv
    from agents.loader import algorithm_class

    recipe = load_recipe(os.path.join(ROOT, SEED_RECIPES[name]))
    assert recipe["model"] == f"agents/models/{name}"
    stages = _stages(name)
    assert recipe["tune_stages"] == [tune_stage_argv(s, [0, 1, 2, 3, 4]) for s in stages]
    for k, (argv, stage) in enumerate(zip(recipe["tune_stages"], stages), start=1):
        from agents.tune import parse_args

        args, specs = parse_args([*argv, "--out", str(tmp_path / f"stage{k}")])
        assert args.num_cpus == 1 and [s.seed for s in specs] == [0, 1, 2, 3, 4]
        for s in specs:
            assert s.env_id == stage["env_id"].replace("-v0", "RL-v0") and s.algo == "ppo" and s.normalize_reward
            assert (s.total_timesteps, s.n_envs, s.fin_frequencies) == (stage["total_timesteps"], 4, (6.0, 8.0, 6.0, 8.0))
            assert (s.eval_episodes, s.eval_seed, s.eval_fin_uncertainty, s.init_model) == (20, 500, 0.0, None)
        spec = specs[0]
        venv = training_env(spec.env_id, spec.n_envs, 0, spec.env_kwargs, fin_frequencies=spec.fin_frequencies)
        model = algorithm_class("ppo")("MlpPolicy", venv, seed=0, device="cpu", **spec.hyperparams)
        for field in ("learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "ent_coef",
                      "use_sde", "sde_sample_freq"):
            assert getattr(model, field) == stage[field], field
        assert model.clip_range(1.0) == stage["clip_range"]
        assert [layer.out_features for layer in model.policy.mlp_extractor.policy_net if hasattr(layer, "out_features")] \
            == stage["net_arch"]
        np.testing.assert_array_equal(model.policy.log_std.detach().numpy(), [stage["log_std_init"]])
        venv.close()


PARITY = [("dive", 0, {}), ("dive", 1, {}), ("yaw", 2, {}),  # the recipes' views: env / sqrt reward, bias 0.1 / 0.15
          ("dive", 1, {"bias_limit": 1.2}), ("yaw", 0, {"bias_limit": 1.2})]  # large angles: terminations, the penalty


@pytest.mark.parametrize("name, stage, changes", PARITY)
def test_native_vec_env_is_agent_env(name, stage, changes, tmp_path):
    """For the same seeds and actions, the VecEnv a trial of the recipe trains on (agents.realistic.training_env with
    the spec's env kwargs and fin frequencies) gives the observations, learner rewards (before normalisation), dones and
    terminal observations of DummyVecEnv over agents.train.make_agent_env envs (vehicle i at fin_frequencies[i % 2]),
    episodes ending by truncation (2 s) and, at large angles, by termination mid-repeat."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.realistic import training_env
    from agents.train import Args, make_agent_env, terminal_penalty

    stage_args = {**_stages(name)[stage], "episode_duration": 2.0, **changes}
    _, (spec,) = _spec(stage_args, tmp_path)
    seed = 11
    native = training_env(spec.env_id, spec.n_envs, seed, spec.env_kwargs, fin_frequencies=spec.fin_frequencies)
    args = Args(**{k: tuple(v) if isinstance(v, list) else v for k, v in stage_args.items()})
    freqs = [args.fin_frequencies[i % len(args.fin_frequencies)] for i in range(args.n_envs)]
    dummy = DummyVecEnv([lambda f=f: make_agent_env(args.env_id, args, f) for f in freqs])
    dummy.seed(seed)
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, size=(160, 4, 1)).astype(np.float32)
    actions[:, 2:] = np.sign(actions[:1, 2:])  # vehicles 2, 3 push one way
    np.testing.assert_array_equal(native.reset(), dummy.reset())
    terminated = truncated = 0
    for a in actions:
        on, rn, dn, infos_n = native.step(a)
        od, rd, dd, infos_d = dummy.step(a)
        np.testing.assert_array_equal(dn, dd)
        np.testing.assert_array_equal(rn, rd)
        np.testing.assert_array_equal(on, od)
        for i in np.flatnonzero(dd):
            np.testing.assert_array_equal(infos_n[i]["terminal_observation"], infos_d[i]["terminal_observation"])
            assert infos_n[i]["TimeLimit.truncated"] == infos_d[i]["TimeLimit.truncated"]
            truncated += infos_d[i]["TimeLimit.truncated"]
            terminated += not infos_d[i]["TimeLimit.truncated"]
            if not infos_d[i]["TimeLimit.truncated"]:  # agents.train's penalty, not the env's cliff
                assert rn[i] == np.float32(terminal_penalty(args))
    assert truncated >= 2
    if changes:
        assert terminated >= 2
    native.close()


def _tiny_spec(**changes):
    from agents.trial import TrialSpec

    base = dict(env_id="BAUVYawRL-v0", seed=3, total_timesteps=128, n_envs=2, eval_episodes=1,
                hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "gamma": 0.97},
                env_kwargs={"episode_duration": 2.0}, normalize_reward=True)
    return TrialSpec(**{**base, **changes})


def test_reward_normalisation_is_saved_and_a_continued_trial_starts_fresh_statistics(tmp_path, monkeypatch):
    """normalize_reward: the trial trains on VecNormalize (rewards only, the model's gamma) and saves its statistics
    beside the model; evaluation reads no statistics (observations are not normalised); a continued trial (init_model)
    starts fresh statistics, as agents.train --init-model does (a stage may change the learner reward)."""
    from agents import load_policy
    from agents.loader import make_eval_env, trained_env
    from agents.trial import check_spec, run_trial

    monkeypatch.setenv(NO_JIT, "1")
    first = tmp_path / "first"
    run_trial(_tiny_spec(), str(first))
    with open(first / "vecnormalize.pkl", "rb") as fh:
        stats = pickle.load(fh)
    assert (stats.norm_obs, stats.norm_reward, stats.gamma) == (False, True, 0.97)
    assert stats.ret_rms.count == pytest.approx(128, abs=1)  # one update per agent step of the 2 vehicles
    with open(first / "trial.json") as fh:
        assert json.load(fh)["spec"]["normalize_reward"] is True
    trained = trained_env(str(first / "model.zip"))
    assert trained.vecnormalize is None  # agents.evaluate / agents.load_policy: no statistics to apply
    env, _ = make_eval_env(trained)
    given = dataclasses.replace(trained, vecnormalize=str(first / "vecnormalize.pkl"))
    policy = load_policy(str(first / "model.zip"), env, record=given)
    assert policy.saved.obs_rms is None  # even given, reward-only statistics leave the observations alone
    env.close()

    rel = os.path.relpath(str(tmp_path), ROOT)
    second = tmp_path / "second"
    run_trial(_tiny_spec(init_model=os.path.join(rel, "first", "model.zip"), total_timesteps=64), str(second))
    with open(second / "vecnormalize.pkl", "rb") as fh:
        assert pickle.load(fh).ret_rms.count == pytest.approx(64, abs=1)  # fresh: not 128 + 64
    with pytest.raises(ValueError, match="normalize_reward"):
        check_spec(_tiny_spec(normalize_reward="yes"))


@pytest.mark.slow
def test_tune_stages_recipe_on_a_tiny_budget(capsys, monkeypatch, tune_in_process):
    """A two-stage `tune_stages` recipe over two seeds (agents.tune's trials in this process, conftest's
    tune_in_process): stage 2's trial of each seed continues stage 1's model of that seed; the shipped folder holds
    the median seed of the last stage, the summary, every seed's model, records and reward statistics under seeds/,
    and each stage's records under stages/."""
    from agents.recipe import main, tune_stage_argv

    monkeypatch.setenv(NO_JIT, "1")
    scratch = os.path.join("runs", f"test_staged_seeds_{os.getpid()}")
    recipe = os.path.join(scratch, "demo.json")
    os.makedirs(os.path.join(ROOT, scratch))
    tiny = {"total_timesteps": 256, "n_steps": 32, "batch_size": 32, "n_epochs": 1, "episode_duration": 2.0}
    stages = [{**s, **tiny} for s in _stages("dive")[:2]]
    try:
        with open(os.path.join(ROOT, recipe), "w") as fh:
            json.dump({"model": os.path.join(scratch, "shipped"),
                       "tune_stages": [tune_stage_argv(s, [0, 1, 2]) for s in stages]}, fh)
        out = os.path.join(scratch, "run")
        overrides = ["seeds=[0,1]", "eval_episodes=1", "object_store_mb=80"]
        with pytest.raises(SystemExit):
            main([recipe, "--out", out, "--from-stage", "3"])
        assert "the recipe has 2 stages" in capsys.readouterr().err
        assert main([recipe, "--out", out, "--set", *overrides]) == 0
        run_dir = os.path.join(ROOT, out)
        stage1 = {}
        for k in (1, 2):
            with open(os.path.join(run_dir, f"stage{k}", "summary.json")) as fh:
                (row,) = json.load(fh)["rows"]
            assert row["seeds"] == [0, 1]
            for seed in (0, 1):
                folder = os.path.join(run_dir, f"stage{k}", os.path.dirname(row["median_seed_folder"]), f"seed{seed}")
                with open(os.path.join(folder, "trial.json")) as fh:
                    spec = json.load(fh)["spec"]
                assert spec["normalize_reward"] and spec["env_kwargs"]["reward_kind"] == ("env" if k == 1 else "sqrt")
                if k == 1:
                    stage1[seed] = os.path.relpath(os.path.join(folder, "model.zip"), ROOT)
                    assert spec["init_model"] is None
                else:  # its own seed's stage-1 model
                    assert spec["init_model"].replace("{seed}", str(seed)) == stage1[seed]
                    assert spec["hyperparams"]["gamma"] == 0.995
        model = os.path.join(run_dir, "model")
        with open(os.path.join(model, "summary.json")) as fh:
            (row,) = json.load(fh)["rows"]
        with open(os.path.join(model, "trial.json")) as fh:
            assert json.load(fh)["spec"]["seed"] == row["median_seed"]
        for seed in (0, 1):
            for part in ("model.zip", "trial.json", "evaluation.json", "curve.json", "vecnormalize.pkl"):
                assert os.path.isfile(os.path.join(model, "seeds", f"seed{seed}", part)), part
            for k in (1, 2):
                for part in ("trial.json", "evaluation.json", "curve.json"):
                    assert os.path.isfile(os.path.join(model, "stages", f"stage{k}", f"seed{seed}", part))
        assert sorted(os.listdir(os.path.join(model, "stages", "stage1"))) == ["seed0", "seed1", "summary.json", "summary.md"]
        # benchmarks.compare's multi-seed machinery reads the folder: every seed's model, the shipped seed, the RL view replay
        import gymnasium as gym

        from agents import load_policy
        from agents.seeds import seed_models, shipped_seed
        from bauv_gym.evaluation import run_episode

        assert sorted(seed_models(model)) == [0, 1] and shipped_seed(model) == row["median_seed"]
        env = gym.make("BAUVDive-v0", observation="state", fin_frequency=8.0, episode_duration=2.0).unwrapped
        policy = load_policy(seed_models(model)[0], env)
        assert policy.config.repeat == 4 and policy.config.bias_limit == 0.1 and policy.config.applied_scale is None
        traj = run_episode(env, policy, seed=500)
        assert len(traj.t) > 10 and np.all(np.abs(traj.fin_angle) <= 0.1 + 1e-6)
        with open(os.path.join(run_dir, "recipe_run.json")) as fh:
            record = json.load(fh)
        assert [r["stage"] for r in record["runs"]] == [1, 2]
        assert all(r["command"].startswith("python -m agents.tune --env-id BAUVDiveRL-v0") for r in record["runs"])
        assert "--init-model" in record["runs"][1]["command"] and "--init-model" not in record["runs"][0]["command"]
        assert ROOT not in json.dumps(record)
    finally:
        shutil.rmtree(os.path.join(ROOT, scratch), ignore_errors=True)


def test_bad_tune_stages_recipes_are_refused(tmp_path):
    from agents.recipe import load_recipe

    for body, message in [({"model": "m", "tune_stages": []}, "non-empty list"),
                          ({"model": "m", "tune_stages": [["--seeds", "0"], ["--seeds", "1"]]}, "differ from stage 1"),
                          ({"model": "m", "tune_stages": [["--out", "x"]]}, "without --out"),
                          ({"model": "m", "tune_stages": [[]], "tune": []}, "one of")]:
        path = tmp_path / "r.json"
        path.write_text(json.dumps(body))
        with pytest.raises(ValueError, match=message):
            load_recipe(str(path))
