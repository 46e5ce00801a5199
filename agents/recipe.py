"""Reproduce a shipped model from its recipe in one command.

    python -m agents.recipe agents/recipes/dive.json              # stages under runs/recipes/dive
    python -m agents.recipe agents/recipes/dive.json --install    # ... then replace agents/models/dive with the result

A recipe (agents/recipes/*.json) is one of three kinds:

- `stages`: the model's agents.train stages with every setting; stage k continues stage k-1's
  model (--init-model). The runner trains them in order, each in its own process
  (`python -m agents.train`, so every stage's train.json records its own command), into
  `<out>/stage<k>/`, then assembles the shipped layout in `<out>/model/`: `model.zip` and
  `train.json` of the last stage, `stages/stage<k>.json` (each stage's train.json) and the staged
  `curve.png` (agents.curves). An interrupted stage continues with
  `python -m agents.train --resume <out>/stage<k>`, then rerun with `--from-stage k+1`.
- `tune`: agents.tune's arguments for one (algorithm, settings) over several seeds. The runner
  runs the sweep into `<out>/tune/` and ships the median seed's trial folder (model, records,
  curve, evaluation) with the summary over seeds and every seed's records under `seeds/`.
- `tune_stages`: a list of agents.tune argument lists, one per stage, over the same seeds; stage k's
  trial of seed s continues stage k-1's model of seed s (the runner adds `--init-model`). Each stage
  runs into `<out>/stage<k>/`; the last is shipped as a `tune` recipe's sweep, plus every stage's
  summary and trial records under `stages/stage<k>/`. `tune_stage_argv` turns an agents.train stage
  into such a stage (the same agent view on the RL id, reward normalisation, PPO settings), e.g.
  agents/recipes/dive-seeds.json from dive.json. An interrupted run continues with --from-stage k
  (stage k-1's folder must hold its summary).

`<out>/recipe_run.json` records the command, the recipe, any overrides and every run's wall time;
paths in all records are relative to the repository root. `--set name=value` overrides a setting
(every stage's, or an agents.tune flag) only to try a recipe on a tiny budget (tests/test_recipe.py);
a run with overrides cannot --install.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import subprocess
import sys
import time
from typing import Any

from . import atomic, cli

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_recipe(path: str) -> dict[str, Any]:
    """The recipe, checked. Two kinds: `stages` (agents.train stages, each naming every agents.train
    setting except the paths) or `tune` (agents.tune's arguments, one setting over several seeds;
    the median seed is shipped)."""
    from .train import Args

    with open(path) as fh:
        recipe = json.load(fh)
    if "model" not in recipe or sum(kind in recipe for kind in KINDS) != 1:
        raise ValueError(f"{path!r}: a recipe names its `model` folder and one of {KINDS}")
    if "tune_stages" in recipe:
        stages = recipe["tune_stages"]
        if not isinstance(stages, list) or not stages or not all(
                isinstance(a, list) and all(isinstance(x, str) for x in a) for a in stages):
            raise ValueError(f"{path!r}: `tune_stages` is a non-empty list of agents.tune argument lists (strings)")
        for k, stage in enumerate(stages, start=1):
            if {"--out", "--init-model"} & set(stage):
                raise ValueError(f"{path!r} stage {k}: without --out and --init-model (the runner gives them)")
            if _seeds(stage) != _seeds(stages[0]):
                raise ValueError(f"{path!r} stage {k}: --seeds {_seeds(stage)} differ from stage 1's {_seeds(stages[0])}")
        return recipe
    if "tune" in recipe:
        if not isinstance(recipe["tune"], list) or not all(isinstance(a, str) for a in recipe["tune"]) or "--out" in recipe["tune"]:
            raise ValueError(f"{path!r}: `tune` is agents.tune's argument list (strings), without --out")
        return recipe
    expected = {f.name for f in dataclasses.fields(Args)} - {"out", "init_model", "resume", "progress_bar"}
    if not recipe["stages"]:
        raise ValueError(f"{path!r}: no stages")
    for k, stage in enumerate(recipe["stages"], start=1):
        given = set(stage.get("args", {}))
        if given != expected:
            raise ValueError(f"{path!r} stage {k}: settings {sorted(expected - given)} missing, {sorted(given - expected)} unknown")
    return recipe


KINDS = ("stages", "tune", "tune_stages")


def _seeds(argv: list[str]) -> list[str]:
    """The values after --seeds in an agents.tune argument list ([] when absent: agents.tune's default)."""
    if "--seeds" not in argv:
        return []
    rest = argv[argv.index("--seeds") + 1:]
    return rest[:next((i for i, a in enumerate(rest) if a.startswith("--")), len(rest))]


def tune_stage_argv(stage: dict[str, Any], seeds: list[int], num_cpus: int = 1) -> list[str]:
    """agents.tune's arguments that train an agents.train stage (`stage`: its settings, as in a `stages`
    recipe) once per seed on the RL id with the same agent view: AgentEnv is RLWrapper with the stage's
    bias limit, repeat, reward kind and scale, no survival offset, agents.train's terminal penalty and
    no applied angle, over the raw env in state mode with the stage's fin uncertainty and episode
    length; vehicle i at fin frequency fin_frequencies[i % len] (agents.train's alternation) and
    seeded seed + i; rewards normalised by VecNormalize; the stage's PPO settings. agents.train's
    evaluation callback and checkpoints have no counterpart (a trial evaluates its final model)."""
    from .train import Args, terminal_penalty

    args = Args(**{k: tuple(v) if isinstance(v, list) else v for k, v in stage.items()})
    if not args.env_id.endswith("-v0") or args.env_id.endswith("RL-v0"):
        raise ValueError(f"env_id={args.env_id!r} is not a raw id (BAUVDive-v0, BAUVYaw-v0, ...)")
    view = {"bias_limit": args.bias_limit, "repeat": args.repeat, "reward_kind": args.reward_kind,
            "reward_scale": args.reward_scale, "reward_offset": 0.0, "terminal_reward": terminal_penalty(args),
            "observe_applied": False, "fin_uncertainty": args.fin_uncertainty, "episode_duration": args.episode_duration}
    ppo = {"learning_rate": args.learning_rate, "n_steps": args.n_steps, "batch_size": args.batch_size,
           "n_epochs": args.n_epochs, "gamma": args.gamma, "gae_lambda": args.gae_lambda, "clip_range": args.clip_range,
           "ent_coef": args.ent_coef, "use_sde": args.use_sde, "sde_sample_freq": args.sde_sample_freq,
           "policy_kwargs": {"net_arch": list(args.net_arch), "log_std_init": args.log_std_init}}
    freqs = [args.fin_frequencies[i % len(args.fin_frequencies)] for i in range(args.n_envs)]
    return ["--env-id", args.env_id[:-len("-v0")] + "RL-v0", "--algo", "ppo", "--seeds", *map(str, seeds),
            "--total-timesteps", str(args.total_timesteps), "--n-envs", str(args.n_envs),
            "--fin-frequencies", *map(repr, freqs), "--env-kwargs", *(f"{k}={v!r}".replace("'", "") for k, v in view.items()),
            "--set", *(f"{k}={v!r}".replace(" ", "") for k, v in ppo.items()),
            "--normalize-reward", str(args.normalize_reward).lower(), "--num-cpus", str(num_cpus)]


def train_argv(settings: dict[str, Any], out: str, init_model: str | None) -> list[str]:
    """agents.train's command line for one stage."""
    argv: list[str] = []
    for name, value in settings.items():
        if value is None:  # terminal_penalty: None is agents.train's default (derived from gamma)
            continue
        flag = "--" + name.replace("_", "-")
        if isinstance(value, bool):
            argv += [flag, "true" if value else "false"]
        elif isinstance(value, (list, tuple)):
            argv += [flag, *map(str, value)]
        else:
            argv += [flag, str(value)]
    argv += ["--out", out, "--progress-bar", "false"]
    if init_model:
        argv += ["--init-model", init_model]
    return argv


def _relative(path: str) -> str:
    """`path` relative to the repository root (where the stages run), refused if it lies outside."""
    rel = os.path.relpath(os.path.abspath(path), REPO)
    if rel.startswith(".."):
        raise ValueError(f"{path!r} lies outside the repository; recipes keep every path inside it")
    return rel


def _assignment(text: str) -> tuple[str, Any]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r} is not name=value")
    try:
        parsed = json.loads(value)
    except ValueError:
        parsed = value
    return name, parsed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recipe", help="agents/recipes/<model>.json")
    parser.add_argument("--out", default=None, help="stage folders, inside the repository (default: runs/recipes/<recipe name>)")
    parser.add_argument("--install", action="store_true", help="replace the recipe's shipped model folder with the result")
    parser.add_argument("--set", nargs="+", type=_assignment, default=[], metavar="NAME=VALUE",
                        help="override a setting of every stage (tiny trial runs; not with --install)")
    parser.add_argument("--from-stage", type=cli.number(1, integer=True), default=1,
                        help="skip the stages before this one (their folders under --out must hold their model)")
    parser.add_argument("--force", action="store_true", help="write into a non-empty --out")
    args = parser.parse_args(argv)
    try:
        recipe = load_recipe(args.recipe)
    except (OSError, ValueError) as err:
        parser.error(str(err))
    name = os.path.splitext(os.path.basename(args.recipe))[0]
    try:
        out = _relative(args.out or os.path.join("runs", "recipes", name))
        recipe_path = _relative(args.recipe)
    except ValueError as err:
        parser.error(str(err))
    overrides = dict(args.set)
    unknown = sorted(set(overrides) - set(recipe["stages"][0]["args"])) if "stages" in recipe else []
    if unknown:
        parser.error(f"--set {unknown}: not settings of the recipe's stages")
    if "tune" in recipe and args.from_stage > 1:
        parser.error("--from-stage applies to staged recipes; this one is an agents.tune run")
    if overrides and args.install:
        parser.error("--install replaces a shipped model; it cannot be combined with --set overrides")
    staged = recipe.get("stages", recipe.get("tune_stages", []))
    if "tune" not in recipe and args.from_stage > len(staged):
        parser.error(f"--from-stage {args.from_stage}: the recipe has {len(staged)} stages")
    previous = os.path.join(out, f"stage{args.from_stage - 1}", "summary.json" if "tune_stages" in recipe else "model.zip")
    if args.from_stage > 1 and not os.path.isfile(os.path.join(REPO, previous)):
        parser.error(f"--from-stage {args.from_stage}: {previous} does not exist")
    if args.from_stage == 1:
        cli.check_out_folder(parser, os.path.join(REPO, out), args.force, in_place=True)

    command = "python -m agents.recipe " + " ".join(argv if argv is not None else sys.argv[1:])
    if "tune" in recipe:
        shutil.rmtree(os.path.join(REPO, out, "tune"), ignore_errors=True)  # no trial of an earlier run in the summary
        runs = [_run(["agents.tune", *recipe["tune"], *flags(overrides), "--out", os.path.join(out, "tune")])]
        model = _assemble_tune(out)
    elif "tune_stages" in recipe:
        runs = _run_tune_stages(recipe, out, overrides, args.from_stage)
        model = _assemble_tune_stages(out, len(recipe["tune_stages"]))
    else:
        runs = _run_stages(recipe, out, overrides, args.from_stage)
        model = _assemble_stages(out, len(recipe["stages"]))
    atomic.write_json(os.path.join(REPO, out, "recipe_run.json"),
                      {"command": command, "recipe": recipe_path, "overrides": overrides, "runs": runs,
                       "wall_time_s": sum(r["wall_time_s"] for r in runs)})
    if args.install:
        target = os.path.join(REPO, recipe["model"])
        staged = target + ".new"
        shutil.rmtree(staged, ignore_errors=True)
        shutil.copytree(model, staged)
        shutil.rmtree(target, ignore_errors=True)
        os.replace(staged, target)
        print(f"installed {out}/model -> {recipe['model']}")
    print(f"{name}: {len(runs)} run(s) in {sum(r['wall_time_s'] for r in runs) / 60:.1f} min -> {out}/model")
    return 0


def flags(settings: dict[str, Any]) -> list[str]:
    """`name=value` overrides as command-line flags (a list value: several arguments)."""
    argv: list[str] = []
    for name, value in settings.items():
        argv += ["--" + name.replace("_", "-"), *(map(str, value) if isinstance(value, list) else [str(value)])]
    return argv


def _run(module_argv: list[str]) -> dict[str, Any]:
    """`python -m <module_argv>` from the repository root; its command and wall time."""
    text = "python -m " + " ".join(module_argv)
    print(text, flush=True)
    start = time.perf_counter()
    _execute(module_argv)
    return {"command": text, "wall_time_s": time.perf_counter() - start}


def _execute(module_argv: list[str]) -> None:
    """Run `python -m <module_argv>` in its own process from the repository root; raise if it fails."""
    subprocess.run([sys.executable, "-m", *module_argv], cwd=REPO, check=True)


def _run_stages(recipe: dict[str, Any], out: str, overrides: dict[str, Any], from_stage: int) -> list[dict[str, Any]]:
    runs = []
    for k, stage in enumerate(recipe["stages"], start=1):
        if k < from_stage:
            continue
        folder = os.path.join(out, f"stage{k}")
        init = os.path.join(out, f"stage{k - 1}", "model.zip") if k > 1 else None
        if os.path.isdir(os.path.join(REPO, folder)):
            shutil.rmtree(os.path.join(REPO, folder))  # a stage starts from an empty folder (agents.train refuses others)
        runs.append({"stage": k, **_run(["agents.train", *train_argv({**stage["args"], **overrides}, folder, init)])})
    return runs


def _run_tune_stages(recipe: dict[str, Any], out: str, overrides: dict[str, Any], from_stage: int) -> list[dict[str, Any]]:
    """Each stage's agents.tune run into `<out>/stage<k>`; from stage 2 every seed's trial continues its
    seed's model of the stage before."""
    runs = []
    for k, stage in enumerate(recipe["tune_stages"], start=1):
        if k < from_stage:
            continue
        folder = os.path.join(out, f"stage{k}")
        shutil.rmtree(os.path.join(REPO, folder), ignore_errors=True)  # no trial of an earlier run in the summary
        init = []
        if k > 1:
            previous = os.path.join(out, f"stage{k - 1}")
            settings = os.path.dirname(_sweep_row(previous)["median_seed_folder"])
            init = ["--init-model", os.path.join(previous, settings, "seed{seed}", "model.zip")]
        runs.append({"stage": k, **_run(["agents.tune", *stage, *flags(overrides), *init, "--out", folder])})
    return runs


def _sweep_row(sweep: str) -> dict[str, Any]:
    """The one (algorithm, settings) row of an agents.tune sweep's summary (`sweep` relative to the repository)."""
    with open(os.path.join(REPO, sweep, "summary.json")) as fh:
        rows = json.load(fh)["rows"]
    if len(rows) != 1:
        raise ValueError(f"{sweep} holds {len(rows)} (algorithm, settings) groups; a shipped model's recipe trains one")
    return rows[0]


def _fresh(folder: str) -> str:
    if os.path.isdir(folder):
        shutil.rmtree(folder)
    os.makedirs(folder)
    return folder


def _assemble_stages(out: str, n_stages: int) -> str:
    """The shipped layout of a staged model in `<out>/model`: the last stage's model and record,
    every stage's record under stages/, the staged curve."""
    from .curves import plot_stages

    model = _fresh(os.path.join(REPO, out, "model"))
    os.makedirs(os.path.join(model, "stages"))
    last = os.path.join(REPO, out, f"stage{n_stages}")
    shutil.copy(os.path.join(last, "model.zip"), os.path.join(model, "model.zip"))
    shutil.copy(os.path.join(last, "train.json"), os.path.join(model, "train.json"))
    for k in range(1, n_stages + 1):
        shutil.copy(os.path.join(REPO, out, f"stage{k}", "train.json"), os.path.join(model, "stages", f"stage{k}.json"))
    plot_stages(model)
    return model


def _assemble_tune(out: str, sweep_name: str = "tune") -> str:
    """The shipped layout of a multi-seed model in `<out>/model` from the sweep `<out>/<sweep_name>`: the
    median seed's trial folder (model.zip, trial.json, curve, evaluation), the summary over seeds, and
    every seed's model and records under seeds/ (benchmarks.compare scores every seed)."""
    sweep = os.path.join(REPO, out, sweep_name)
    row = _sweep_row(os.path.join(out, sweep_name))
    model = _fresh(os.path.join(REPO, out, "model"))
    for name in os.listdir(os.path.join(sweep, row["median_seed_folder"])):
        shutil.copy(os.path.join(sweep, row["median_seed_folder"], name), model)
    for name in ("summary.json", "summary.md"):
        shutil.copy(os.path.join(sweep, name), model)
    seeds_dir = os.path.dirname(os.path.join(sweep, row["median_seed_folder"]))
    for seed in row["seeds"]:
        target = os.path.join(model, "seeds", f"seed{seed}")
        os.makedirs(target)
        for name in ("model.zip", "trial.json", "evaluation.json", "curve.json", "vecnormalize.pkl"):
            if name != "vecnormalize.pkl" or os.path.isfile(os.path.join(seeds_dir, f"seed{seed}", name)):
                shutil.copy(os.path.join(seeds_dir, f"seed{seed}", name), target)
    return model


def _assemble_tune_stages(out: str, n_stages: int) -> str:
    """A `tune_stages` model in `<out>/model`: the last stage shipped as a `tune` recipe's sweep
    (_assemble_tune), plus each stage's summary and every seed's trial records under stages/stage<k>/."""
    model = _assemble_tune(out, f"stage{n_stages}")
    for k in range(1, n_stages + 1):
        sweep = os.path.join(out, f"stage{k}")
        row = _sweep_row(sweep)
        target = os.path.join(model, "stages", f"stage{k}")
        os.makedirs(target)
        for name in ("summary.json", "summary.md"):
            shutil.copy(os.path.join(REPO, sweep, name), target)
        settings = os.path.dirname(os.path.join(REPO, sweep, row["median_seed_folder"]))
        for seed in row["seeds"]:
            os.makedirs(os.path.join(target, f"seed{seed}"))
            for name in ("trial.json", "evaluation.json", "curve.json"):
                shutil.copy(os.path.join(settings, f"seed{seed}", name), os.path.join(target, f"seed{seed}"))
    return model


if __name__ == "__main__":
    raise SystemExit(main())
