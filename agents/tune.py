"""Multi-seed training and hyperparameter sweeps on Ray Tune (the `scale` extra).

    python -m agents.tune --env-id BAUVDiveRL-v0 --algo ppo --seeds 0 1 2 3 4 --out runs/tune/dive
    python -m agents.tune --env-id BAUVYawRL-v0 --algo ppo sac --seeds 0 1 2 --grid learning_rate=1e-4,3e-4 \\
        --set n_steps=1024 --out runs/tune/yaw_lr
    python -m agents.tune ... --address auto          # an existing Ray cluster instead of a local one

Every combination of --algo x --grid values x --seeds is one Ray Tune trial (a grid search) that
runs `agents.trial.run_trial`: it trains that (algorithm, seed, settings) and writes its model,
curve and evaluation into `<out>/<env id>/<algo>/<settings>/seed<k>/`. When all trials have
ended, `<out>/summary.json` and `summary.md` give each (algorithm, settings) the IQM over seeds with
a stratified-bootstrap CI and its median seed (agents.aggregate). Ray's own records go to
`<out>/ray/`. Without --address, `ray.init()` starts a local instance limited to --num-cpus CPUs
and --object-store-mb of object store; each trial asks for --cpus-per-trial. On a cluster, every
node needs this checkout installed (`pip install -e ".[rl,scale]"`) and --out on a shared disk.

Hyperparameters are SB3's keyword names (`--set n_steps=1024`, `--grid gamma=0.99,0.995`);
values are Python literals. Every trial's settings are checked before Ray starts (exit status 2).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import itertools
import os
from typing import Any

from . import cli

from .loader import ALGORITHMS
from .trial import TrialSpec, check_spec, init_model_path


def _assignment(text: str) -> tuple[str, Any]:
    """argparse type: name=literal."""
    name, sep, value = text.partition("=")
    if not sep or not name.isidentifier():
        raise argparse.ArgumentTypeError(f"{text!r} is not name=value")
    return name, _literal(value)


def _grid(text: str) -> tuple[str, list[Any]]:
    """argparse type: name=v1,v2,..."""
    name, sep, values = text.partition("=")
    if not sep or not name.isidentifier() or not values:
        raise argparse.ArgumentTypeError(f"{text!r} is not name=value1,value2,...")
    parsed = _literal(f"[{values}]")
    if not isinstance(parsed, list) or not parsed:
        raise argparse.ArgumentTypeError(f"{text!r}: the values must be a comma-separated list")
    return name, parsed


def _literal(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text  # a bare word: a string ("MlpPolicy", "auto")


def settings_name(hyperparams: dict[str, Any]) -> str:
    """Folder name of a settings combination: `default`, or `name=value` pairs joined by `,`."""
    if not hyperparams:
        return "default"
    return ",".join(f"{k}={v}" for k, v in sorted(hyperparams.items())).replace("/", "_").replace(" ", "")


def trial_specs(args: argparse.Namespace) -> list[TrialSpec]:
    grid_names = [name for name, _ in args.grid]
    combos = [dict(zip(grid_names, values)) for values in itertools.product(*(v for _, v in args.grid))]
    fixed = dict(args.set)
    return [TrialSpec(env_id=args.env_id, algo=algo, seed=seed, total_timesteps=args.total_timesteps, n_envs=args.n_envs,
                      hyperparams={**fixed, **combo}, env_kwargs=dict(args.env_kwargs), eval_episodes=args.eval_episodes,
                      eval_seed=args.eval_seed, eval_fin_uncertainty=args.eval_fin_uncertainty, n_stack=args.n_stack,
                      nominal_share=args.nominal_share, init_model=args.init_model, fin_frequencies=tuple(args.fin_frequencies),
                      normalize_reward=args.normalize_reward)
            for algo in args.algo for combo in combos for seed in args.seeds]


def trial_folder(out: str, spec: TrialSpec) -> str:
    return os.path.join(out, spec.env_id, spec.algo, settings_name(spec.hyperparams), f"seed{spec.seed}")


def _trainable(config: dict[str, Any]) -> None:
    """One Ray Tune trial: `config["trial"]["spec"]` (a TrialSpec as a dict) into `config["trial"]["folder"]`."""
    from ray import tune

    from .trial import run_trial

    trial = config["trial"]
    tune.report(run_trial(TrialSpec(**trial["spec"]), trial["folder"]))


def parse_args(argv: list[str] | None = None) -> tuple[argparse.Namespace, list[TrialSpec]]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default="BAUVDiveRL-v0")
    parser.add_argument("--algo", nargs="+", choices=ALGORITHMS, default=["ppo"])
    parser.add_argument("--seeds", nargs="+", type=cli.number(0, 2**31 - 1, integer=True), default=[0, 1, 2, 3, 4])
    parser.add_argument("--total-timesteps", type=cli.number(1, integer=True), default=200_000)
    parser.add_argument("--n-envs", type=cli.number(1, integer=True), default=4, help="vehicles of the native VecEnv")
    parser.add_argument("--set", nargs="+", type=_assignment, default=[], metavar="NAME=VALUE",
                        help="a hyperparameter for every trial")
    parser.add_argument("--grid", nargs="+", type=_grid, default=[], metavar="NAME=V1,V2",
                        help="a hyperparameter swept over its values (one trial per combination and seed)")
    parser.add_argument("--env-kwargs", nargs="+", type=_assignment, default=[], metavar="NAME=VALUE",
                        help="keyword arguments of the RL id (e.g. repeat=4, fin_frequency=6.0)")
    parser.add_argument("--n-stack", type=cli.number(1, 64, integer=True), default=1,
                        help="frames side by side (SB3's VecFrameStack; agents.realistic); 1: none")
    parser.add_argument("--nominal-share", type=cli.number(0, 1, high_open=True), default=0.0,
                        help="on a realistic RL id: this share of the vehicles on its nominal id (needs --env-kwargs observe_applied=False)")
    parser.add_argument("--fin-frequencies", nargs="+", type=cli.number(0, low_open=True), default=[], metavar="HZ",
                        help="split the training vehicles equally over these fin frequencies (e.g. 6 8, the realistic track's)")
    parser.add_argument("--init-model", default=None, metavar="ZIP",
                        help="continue this model instead of a fresh one (relative to the repository; {seed}: the trial's seed), "
                             "e.g. agents/models/dive-rl/seeds/seed{seed}/model.zip")
    parser.add_argument("--normalize-reward", type=cli.boolean, default=False, metavar="{true,false}",
                        help="SB3's VecNormalize on the rewards only (as agents.train), saved as vecnormalize.pkl beside the model")
    parser.add_argument("--eval-episodes", type=cli.number(1, integer=True), default=20)
    parser.add_argument("--eval-seed", type=cli.number(0, 2**31 - 1, integer=True), default=500)
    parser.add_argument("--eval-fin-uncertainty", type=cli.number(0, 1, high_open=True), default=0.0,
                        help="0: nominal evaluation episodes (fin scale 1)")
    parser.add_argument("--out", default="runs/tune")
    parser.add_argument("--force", action="store_true", help="write into a non-empty --out")
    cli.add_ray_arguments(parser)
    parser.add_argument("--cpus-per-trial", type=cli.number(0, low_open=True), default=1.0)
    args = parser.parse_args(argv)
    names = [name for name, _ in args.grid]
    if len(set(names)) != len(names) or set(names) & {name for name, _ in args.set}:
        parser.error("each hyperparameter may be given once, in --set or in --grid")
    if len(set(args.seeds)) != len(args.seeds):
        parser.error(f"--seeds {args.seeds}: each seed once")
    specs = trial_specs(args)
    for spec in {(s.algo, settings_name(s.hyperparams)): s for s in specs}.values():
        try:
            check_spec(spec)
        except ValueError as err:
            parser.error(f"--algo {spec.algo} with {settings_name(spec.hyperparams)}: {err}")
    for spec in specs:  # the continued model of every seed
        if spec.init_model is not None and not os.path.isfile(init_model_path(spec)):
            parser.error(f"--init-model {spec.init_model!r}: {init_model_path(spec)!r} (seed {spec.seed}) does not exist")
    cli.check_out_folder(parser, args.out, args.force, in_place=True)
    return args, specs


def fit(args: argparse.Namespace, configs: list[dict[str, Any]]) -> list[str]:
    """Train every trial (`{"spec": TrialSpec as a dict, "folder": ...}`) on Ray Tune; the failed trials' errors."""
    import ray
    from ray import tune

    cli.start_ray(args)  # local instance, or the cluster at --address (shared with benchmarks.tune_classical)
    try:
        tuner = tune.Tuner(
            tune.with_resources(_trainable, {"cpu": args.cpus_per_trial}),
            param_space={"trial": tune.grid_search(configs)},
            tune_config=tune.TuneConfig(reuse_actors=True),
            run_config=tune.RunConfig(name="tune", storage_path=os.path.join(os.path.abspath(args.out), "ray"), verbose=0),
        )
        results = tuner.fit()
        return [str(r.error) for r in results if r.error is not None]
    finally:
        ray.shutdown()


def run(args: argparse.Namespace, specs: list[TrialSpec]) -> list[dict[str, Any]]:
    """The sweep on Ray Tune (`fit`), then the summary over seeds (agents.aggregate.write_summary)."""
    from .aggregate import write_summary

    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    errors = fit(args, [{"spec": dataclasses.asdict(s), "folder": trial_folder(out, s)} for s in specs])
    rows = write_summary(out)
    if errors:
        raise RuntimeError(f"{len(errors)} of {len(specs)} trials failed; the first: {errors[0]}")
    return rows


def main(argv: list[str] | None = None) -> int:
    from .aggregate import markdown

    args, specs = parse_args(argv)
    print(f"{len(specs)} trials on Ray Tune -> {args.out}")
    rows = run(args, specs)
    print(markdown(rows), end="")
    return 0


if __name__ == "__main__":
    cli.run_main(main, "agents.tune")
