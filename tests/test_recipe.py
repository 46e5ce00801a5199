"""agents/recipes/*.json: the shipped models' stages as they ran, and the one-command runner on a tiny budget."""

import dataclasses
import json
import os
import shutil

import pytest

pytest.importorskip("stable_baselines3")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# staged (agents.train) recipes of the one-seed models, no longer shipped (their records: agents/records/<name>-1seed/)
RECIPES = {"dive": "agents/recipes/dive.json", "yaw": "agents/recipes/yaw.json"}
TUNE_RECIPES = {"dive-rl": "agents/recipes/dive-rl.json", "yaw-rl": "agents/recipes/yaw-rl.json",
                "yaw-rl-realistic": "agents/recipes/yaw-rl-realistic.json"}  # agents.tune, 5 seeds
SEED_RECIPES = {"dive": "agents/recipes/dive-seeds.json", "yaw": "agents/recipes/yaw-seeds.json"}  # RECIPES over 5 seeds
TINY = ["total_timesteps=256", "n_envs=1", "subproc=false", "n_steps=128", "batch_size=64", "n_epochs=1",
        "eval_freq=128", "n_eval_episodes=1", "checkpoint_freq=128", "episode_duration=2.0"]


def test_every_shipped_model_has_a_recipe():
    """Each folder under agents/models is the `model` of exactly one recipe (two recipes of one folder would replace
    each other's model on --install); the one-seed recipes install elsewhere (agents/models/<name>-1seed)."""
    shipped = sorted(d for d in os.listdir(os.path.join(ROOT, "agents", "models"))
                     if os.path.isfile(os.path.join(ROOT, "agents", "models", d, "model.zip")))
    assert shipped == sorted({**SEED_RECIPES, **TUNE_RECIPES})
    folders = {}
    for name in sorted(os.listdir(os.path.join(ROOT, "agents", "recipes"))):
        with open(os.path.join(ROOT, "agents", "recipes", name)) as fh:
            folders.setdefault(json.load(fh)["model"], []).append(f"agents/recipes/{name}")
    for name in shipped:
        assert folders[f"agents/models/{name}"] == [{**SEED_RECIPES, **TUNE_RECIPES}[name]]
    assert all(len(recipes) == 1 for recipes in folders.values()), folders
    for name, path in RECIPES.items():
        assert folders[f"agents/models/{name}-1seed"] == [path] and f"{name}-1seed" not in shipped


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_recipe_stages_are_the_recorded_runs(name, tmp_path):
    """Each stage's settings are those its as-run record holds (paths aside), and the runner's
    command line for it parses back to exactly those settings in agents.train."""
    from agents.recipe import load_recipe, train_argv
    from agents.train import parse_args

    recipe = load_recipe(os.path.join(ROOT, RECIPES[name]))
    previous_steps = 0
    for k, stage in enumerate(recipe["stages"], start=1):
        with open(os.path.join(ROOT, stage["as_run"])) as fh:
            as_run = json.load(fh)
        recorded = {key: value for key, value in as_run["args"].items() if key not in ("out", "init_model", "progress_bar")}
        assert recorded == {key: stage["args"][key] for key in recorded}
        assert set(stage["args"]) - set(recorded) <= {"use_sde", "sde_sample_freq"}  # added after the early stages ran
        assert stage["args"]["use_sde"] is False and stage["args"]["sde_sample_freq"] == -1
        assert bool(as_run["args"].get("init_model")) == (k > 1)  # each stage continues the previous one
        assert as_run["timesteps"] > previous_steps and stage["recorded_timesteps"] == as_run["timesteps"]
        previous_steps = as_run["timesteps"]
        stand_in = None
        if k > 1:  # --init-model must name a file (the one-seed models themselves are no longer shipped)
            stand_in = str(tmp_path / f"stage{k - 1}.zip")
            open(stand_in, "w").close()
        args = parse_args(train_argv(stage["args"], str(tmp_path / f"stage{k}"), stand_in))
        parsed = {key: list(v) if isinstance(v, tuple) else v for key, v in dataclasses.asdict(args).items()}
        assert {key: parsed[key] for key in stage["args"]} == stage["args"]


@pytest.mark.parametrize("name", sorted(set(TUNE_RECIPES) - {"yaw-rl-realistic"}))  # that one: test_realistic_training.py
def test_tune_recipes_train_stock_ppo_at_the_acceptance_budget(name, tmp_path):
    """The multi-seed recipes parse in agents.tune to five stock-PPO trials, seeds 0-4, at docs/rl.md's acceptance
    budget (200k steps, 4 vehicles of the native VecEnv, 20 nominal validation episodes from seed 500) on one CPU;
    an installed folder holds every seed's model and records and ships the summary's median seed."""
    from agents.recipe import load_recipe
    from agents.tune import parse_args

    recipe = load_recipe(os.path.join(ROOT, TUNE_RECIPES[name]))
    assert recipe["model"] == f"agents/models/{name}"
    args, specs = parse_args([*recipe["tune"], "--out", str(tmp_path / "out")])
    plane = name.split("-")[0]
    assert args.num_cpus == 1
    assert [s.seed for s in specs] == [0, 1, 2, 3, 4]
    for s in specs:
        assert (s.env_id, s.algo, s.hyperparams, s.env_kwargs) == (f"BAUV{plane.capitalize()}RL-v0", "ppo", {}, {})
        assert (s.total_timesteps, s.n_envs, s.eval_episodes, s.eval_seed, s.eval_fin_uncertainty) == (200_000, 4, 20, 500, 0.0)
    folder = os.path.join(ROOT, recipe["model"])
    if not os.path.isdir(folder):
        pytest.skip(f"{recipe['model']} not installed")
    with open(os.path.join(folder, "summary.json")) as fh:
        (row,) = json.load(fh)["rows"]
    with open(os.path.join(folder, "trial.json")) as fh:
        assert json.load(fh)["spec"]["seed"] == row["median_seed"]
    assert row["seeds"] == [0, 1, 2, 3, 4]
    for seed in row["seeds"]:
        for part in ("model.zip", "trial.json", "evaluation.json", "curve.json"):
            assert os.path.isfile(os.path.join(folder, "seeds", f"seed{seed}", part))


# Each stage (each Ray trial) is a fresh Python process: on the numpy path it skips numba's compilation
# of the step kernel (~6 s CPU a process), which would dominate these tiny budgets. The compiled path
# equals the numpy path bit for bit (tests/test_vector.py, tests/test_realism.py).
NO_JIT = "BAUV_GYM_DISABLE_JIT"


@pytest.mark.slow
def test_recipe_runner_on_a_tiny_budget(capsys, monkeypatch):
    """The yaw recipe with every stage shrunk: stage k continues stage k-1, the shipped layout is
    assembled, and every record keeps its paths inside the repository."""
    from agents.recipe import main

    monkeypatch.setenv(NO_JIT, "1")

    out = os.path.join("runs", f"test_recipe_{os.getpid()}")  # inside the repository (runs/ is git-ignored)
    with pytest.raises(SystemExit) as exit_info:
        main([RECIPES["yaw"], "--out", out, "--install", "--set", *TINY])
    assert exit_info.value.code == 2 and "cannot be combined" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([RECIPES["yaw"], "--out", "/tmp/elsewhere"])
    assert "outside the repository" in capsys.readouterr().err
    try:
        assert main([RECIPES["yaw"], "--out", out, "--set", *TINY]) == 0
        folder = os.path.join(ROOT, out)
        steps = []
        for k in (1, 2, 3):
            with open(os.path.join(folder, f"stage{k}", "train.json")) as fh:
                record = json.load(fh)
            steps.append(record["timesteps"])
            assert record["args"]["init_model"] == (os.path.join(out, f"stage{k - 1}", "model.zip") if k > 1 else "")
            assert record["args"]["bias_limit"] == (0.15 if k == 3 else 0.1)  # the recipe's own settings, not the overrides'
            assert ROOT not in json.dumps(record) and "/tmp" not in json.dumps(record)
        assert steps[0] < steps[1] < steps[2]  # continued, not restarted
        model = os.path.join(folder, "model")
        assert sorted(os.listdir(os.path.join(model, "stages"))) == ["stage1.json", "stage2.json", "stage3.json"]
        assert os.path.getsize(os.path.join(model, "model.zip")) > 1000 and os.path.getsize(os.path.join(model, "curve.png")) > 1000
        with open(os.path.join(folder, "recipe_run.json")) as fh:
            run = json.load(fh)
        assert run["recipe"] == RECIPES["yaw"] and run["overrides"]["total_timesteps"] == 256
        assert [r["stage"] for r in run["runs"]] == [1, 2, 3] and all(r["wall_time_s"] > 0 for r in run["runs"])
        assert all(r["command"].startswith("python -m agents.train ") for r in run["runs"])
        assert ROOT not in json.dumps(run)
    finally:
        shutil.rmtree(os.path.join(ROOT, out), ignore_errors=True)


@pytest.mark.slow
def test_a_tune_recipe_ships_the_median_seed(capsys, monkeypatch, tune_in_process):
    """A recipe of kind `tune` on a tiny budget: agents.tune over two seeds (trials in this process, conftest's
    tune_in_process; tests/test_tune.py runs them on Ray), then the median seed's trial folder, the summary and
    every seed's records in `<out>/model`."""
    from agents.recipe import main

    monkeypatch.setenv(NO_JIT, "1")

    scratch = os.path.join("runs", f"test_recipe_tune_{os.getpid()}")
    recipe = os.path.join(scratch, "demo.json")
    os.makedirs(os.path.join(ROOT, scratch))
    try:
        with open(os.path.join(ROOT, recipe), "w") as fh:
            json.dump({"model": os.path.join(scratch, "shipped"),
                       "tune": ["--env-id", "BAUVYawRL-v0", "--algo", "ppo", "--seeds", "0", "1", "2",
                                "--total-timesteps", "200000", "--num-cpus", "1", "--object-store-mb", "80"]}, fh)
        out = os.path.join(scratch, "run")
        tiny = ["seeds=[0,1]", "total_timesteps=128", "n_envs=2", 'set=["n_steps=32","batch_size=32","n_epochs=1"]',
                'env_kwargs=["episode_duration=2.0"]', "eval_episodes=1"]
        assert main([recipe, "--out", out, "--set", *tiny]) == 0
        model = os.path.join(ROOT, out, "model")
        with open(os.path.join(model, "summary.json")) as fh:
            row = json.load(fh)["rows"][0]
        assert row["seeds"] == [0, 1]  # the overrides reached agents.tune
        with open(os.path.join(model, "trial.json")) as fh:
            shipped = json.load(fh)
        assert shipped["spec"]["seed"] == row["median_seed"] and shipped["timesteps"] >= 128
        assert os.path.getsize(os.path.join(model, "model.zip")) > 1000
        assert sorted(os.listdir(os.path.join(model, "seeds"))) == ["seed0", "seed1"]
        assert os.path.getsize(os.path.join(model, "seeds", "seed0", "model.zip")) > 1000  # every seed's model (benchmarks.compare)
        with open(os.path.join(ROOT, out, "recipe_run.json")) as fh:
            run = json.load(fh)
        assert run["runs"][0]["command"].startswith("python -m agents.tune --env-id BAUVYawRL-v0")
        assert ROOT not in json.dumps(run)
    finally:
        shutil.rmtree(os.path.join(ROOT, scratch), ignore_errors=True)
