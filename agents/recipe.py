"""Reproduce a shipped model from its recipe in one command.

    python -m agents.recipe agents/recipes/dive.json              # stages under runs/recipes/dive
    python -m agents.recipe agents/recipes/dive.json --install    # ... then replace agents/models/dive with the result

A recipe (agents/recipes/*.json) lists the model's agents.train stages with every setting; stage k
continues stage k-1's model (--init-model). The runner trains them in order, each in its own
process (`python -m agents.train`, so every stage's train.json records its own command), into
`<out>/stage<k>/`, then assembles the shipped layout in `<out>/model/`: `model.zip` and
`train.json` of the last stage, `stages/stage<k>.json` (each stage's train.json) and the staged
`curve.png` (agents.curves). `<out>/recipe_run.json` records the command, the recipe, any
overrides and every stage's wall time. Paths in all of these are relative to the repository root.

`--set name=value` overrides a setting of every stage (only to try a recipe on a tiny budget,
tests/test_recipe.py); a run with overrides cannot --install. An interrupted stage continues with
`python -m agents.train --resume <out>/stage<k>`, then rerun with `--from-stage k+1`.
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

from benchmarks import atomic, cli

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_recipe(path: str) -> dict[str, Any]:
    """The recipe, checked: every stage names every agents.train setting except the paths."""
    from .train import Args

    with open(path) as fh:
        recipe = json.load(fh)
    expected = {f.name for f in dataclasses.fields(Args)} - {"out", "init_model", "resume", "progress_bar"}
    if not recipe.get("stages"):
        raise ValueError(f"{path!r}: no stages")
    for k, stage in enumerate(recipe["stages"], start=1):
        given = set(stage.get("args", {}))
        if given != expected:
            raise ValueError(f"{path!r} stage {k}: settings {sorted(expected - given)} missing, {sorted(given - expected)} unknown")
    return recipe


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
    unknown = sorted(set(overrides) - set(recipe["stages"][0]["args"]))
    if unknown:
        parser.error(f"--set {unknown}: not settings of the recipe's stages")
    if overrides and args.install:
        parser.error("--install replaces a shipped model; it cannot be combined with --set overrides")
    if args.from_stage > len(recipe["stages"]):
        parser.error(f"--from-stage {args.from_stage}: the recipe has {len(recipe['stages'])} stages")
    if args.from_stage > 1 and not os.path.isfile(os.path.join(REPO, out, f"stage{args.from_stage - 1}", "model.zip")):
        parser.error(f"--from-stage {args.from_stage}: {out}/stage{args.from_stage - 1}/model.zip does not exist")
    if args.from_stage == 1:
        cli.check_out_folder(parser, os.path.join(REPO, out), args.force, in_place=True)

    command = "python -m agents.recipe " + " ".join(argv if argv is not None else sys.argv[1:])
    runs = []
    for k, stage in enumerate(recipe["stages"], start=1):
        if k < args.from_stage:
            continue
        folder = os.path.join(out, f"stage{k}")
        init = os.path.join(out, f"stage{k - 1}", "model.zip") if k > 1 else None
        if os.path.isdir(os.path.join(REPO, folder)):
            shutil.rmtree(os.path.join(REPO, folder))  # a stage starts from an empty folder (agents.train refuses others)
        stage_argv = train_argv({**stage["args"], **overrides}, folder, init)
        print(f"stage {k}/{len(recipe['stages'])}: python -m agents.train {' '.join(stage_argv)}", flush=True)
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "agents.train", *stage_argv], cwd=REPO, check=True)
        runs.append({"stage": k, "command": "python -m agents.train " + " ".join(stage_argv),
                     "wall_time_s": time.perf_counter() - start})
    model = os.path.join(REPO, out, "model")
    if os.path.isdir(model):
        shutil.rmtree(model)
    os.makedirs(os.path.join(model, "stages"))
    last = os.path.join(REPO, out, f"stage{len(recipe['stages'])}")
    shutil.copy(os.path.join(last, "model.zip"), os.path.join(model, "model.zip"))
    shutil.copy(os.path.join(last, "train.json"), os.path.join(model, "train.json"))
    for k in range(1, len(recipe["stages"]) + 1):
        shutil.copy(os.path.join(REPO, out, f"stage{k}", "train.json"), os.path.join(model, "stages", f"stage{k}.json"))
    from .curves import plot_stages

    plot_stages(model)
    atomic.write_json(os.path.join(REPO, out, "recipe_run.json"),
                      {"command": command, "recipe": recipe_path, "overrides": overrides, "stages": runs,
                       "wall_time_s": sum(r["wall_time_s"] for r in runs)})
    if args.install:
        target = os.path.join(REPO, recipe["model"])
        staged = target + ".new"
        shutil.rmtree(staged, ignore_errors=True)
        shutil.copytree(model, staged)
        shutil.rmtree(target, ignore_errors=True)
        os.replace(staged, target)
        print(f"installed {out}/model -> {recipe['model']}")
    print(f"{name}: {len(runs)} stage(s) in {sum(r['wall_time_s'] for r in runs) / 60:.1f} min -> {out}/model")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
