"""Train PPO (stable-baselines3) on a randomised BAUV env.

    python -m agents.train --env-id BAUVDive-v0 --total-timesteps 300000 --out agents/models/dive

Writes `<out>/model.zip` (the policy), `<out>/train.json` (command, settings, wall time),
`<out>/curve.png` (evaluation return against steps), TensorBoard logs and checkpoints under
`<out>/runs/`.

Every argument is checked before training starts (exit status 2 with the valid range). Training
writes into --out in place: a non-empty --out, and anything under the shipped agents/models/, is
written only with --force. Boolean flags take true/false, 1/0 or yes/no.

    python -m agents.train --resume runs/dive [--total-timesteps 600000]

continues an interrupted (or finished, with a larger total) run from its last checkpoint under
`<run>/runs/checkpoints/`: the model with its step count, the reward-normalisation statistics saved
with it, and the evaluation history, which the new evaluations extend. The run's recorded settings
(`<run>/runs/args.json`) apply; only --total-timesteps (not below the recorded one), --progress-bar
and --subproc may be given with it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import re
import sys
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import atomic, cli


@dataclass
class Args:
    env_id: str = "BAUVDive-v0"
    total_timesteps: int = 300_000
    seed: int = 0
    n_envs: int = 2
    subproc: bool = True  # SubprocVecEnv (one process per env) instead of DummyVecEnv
    out: str = "agents/models/dive"
    # agent view (agents/wrappers.py; replayed at evaluation by agents.load_policy)
    repeat: int = 4  # env steps per agent step: 32 Hz decisions at the default 8 Hz fin rate
    bias_limit: float = 0.35  # rad, |beta| the agent can command
    reward_scale: float = 0.1
    terminal_penalty: float | None = None  # None: as bad as the largest cost forever, see terminal_penalty()
    reward_kind: str = "env"  # "env": the env's cost rate; "sqrt": its square root (agents/wrappers.py)
    fin_uncertainty: float = 0.25
    episode_duration: float = 60.0  # s (shorter only for smoke tests)
    fin_frequencies: tuple[float, ...] = (6.0, 8.0)  # each training env is given one of these
    # PPO
    learning_rate: float = 3e-4
    n_steps: int = 1024
    batch_size: int = 256
    n_epochs: int = 10
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -1.0
    use_sde: bool = False  # generalised state-dependent exploration: smooth, low-frequency action noise
    sde_sample_freq: int = -1  # steps between noise-matrix resamples (-1: once per rollout)
    net_arch: tuple[int, ...] = (64, 64)
    eval_freq: int = 20_000  # learner steps between evaluations (all envs together)
    n_eval_episodes: int = 4
    checkpoint_freq: int = 100_000
    normalize_reward: bool = True  # VecNormalize on rewards only (training-side; the policy needs no stats)
    progress_bar: bool = True
    init_model: str = ""  # continue training this saved model (its policy and optimiser), e.g. a second stage
    resume: str = ""  # run folder to continue from its last checkpoint (see the module docstring)


SHIPPED_MODELS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "models")  # never replaced without --force
_ANY = cli.number()
ARG_TYPES = {  # the valid range of each numeric argument, checked in the parent before any worker starts
    "total_timesteps": cli.number(1, integer=True),
    "seed": cli.number(0, 2**31 - 1, integer=True),
    "n_envs": cli.number(1, integer=True),
    "repeat": cli.number(1, integer=True),
    "bias_limit": cli.number(0, math.pi, low_open=True),  # the env's max_bias_angle is checked below
    "reward_scale": cli.number(0, low_open=True),
    "terminal_penalty": _ANY,
    "fin_uncertainty": cli.number(0, 1, high_open=True),
    "episode_duration": cli.number(0, low_open=True),
    "fin_frequencies": cli.number(0, 20.0, low_open=True),
    "learning_rate": cli.number(0, low_open=True),
    "n_steps": cli.number(1, integer=True),
    "batch_size": cli.number(2, integer=True),  # SB3 normalises advantages over the batch
    "n_epochs": cli.number(1, integer=True),
    "gamma": cli.number(0, 1, high_open=True),  # 1 would make the default terminal penalty infinite
    "gae_lambda": cli.number(0, 1),
    "clip_range": cli.number(0, low_open=True),
    "ent_coef": cli.number(0),
    "log_std_init": _ANY,
    "sde_sample_freq": cli.number(-1, integer=True),
    "net_arch": cli.number(1, integer=True),
    "eval_freq": cli.number(1, integer=True),
    "n_eval_episodes": cli.number(1, integer=True),
    "checkpoint_freq": cli.number(1, integer=True),
}
CHOICES = {"reward_kind": ("env", "sqrt")}
RESUME_FLAGS = {"resume", "total_timesteps", "progress_bar", "subproc", "force"}  # the rest is the run's record
CHECKPOINT_NAME = re.compile(r"ppo_(\d+)_steps\.zip")


class Checkpoint(NamedTuple):
    model: str  # ppo_<steps>_steps.zip
    vecnormalize: str  # ppo_vecnormalize_<steps>_steps.pkl, written before the model
    timesteps: int


def checkpoint_dir(run: str) -> str:
    return os.path.join(run, "runs", "checkpoints")


def last_checkpoint(run: str) -> Checkpoint | None:
    """The checkpoint with the most steps in `run`, or None."""
    folder = checkpoint_dir(run)
    names = os.listdir(folder) if os.path.isdir(folder) else []
    steps = [int(m.group(1)) for m in map(CHECKPOINT_NAME.fullmatch, names) if m]
    if not steps:
        return None
    return _checkpoint_at(folder, max(steps))


def _checkpoint_at(folder: str, n: int) -> Checkpoint:
    return Checkpoint(os.path.join(folder, f"ppo_{n}_steps.zip"),
                      os.path.join(folder, f"ppo_vecnormalize_{n}_steps.pkl"), n)


def _build_parser(suppress_defaults: bool = False) -> argparse.ArgumentParser:
    """`suppress_defaults`: the parsed namespace holds only the flags actually given."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        shown = argparse.SUPPRESS if suppress_defaults else default
        if isinstance(default, bool):
            parser.add_argument(flag, type=cli.boolean, default=shown, metavar="{true,false}")
        elif isinstance(default, tuple):
            parser.add_argument(flag, type=ARG_TYPES[f.name], nargs="+", default=shown)
        elif f.name in CHOICES:
            parser.add_argument(flag, choices=CHOICES[f.name], default=shown)
        else:
            parser.add_argument(flag, type=ARG_TYPES.get(f.name, str), default=shown)
    parser.add_argument("--force", action="store_true", default=argparse.SUPPRESS if suppress_defaults else False,
                        help="write into a non-empty --out (required for the shipped models under agents/models/)")
    return parser


def parse_args(argv: list[str] | None = None) -> Args:
    """Parse and check every argument here, in the parent: workers would hide the errors."""
    parser = _build_parser()
    ns = parser.parse_args(argv)
    if ns.resume:
        args = _resume_args(parser, vars(_build_parser(suppress_defaults=True).parse_args(argv)))
    else:
        values = {f.name: getattr(ns, f.name) for f in dataclasses.fields(Args)}
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
        args = Args(**values)
        cli.check_out_folder(parser, args.out, ns.force, protected=SHIPPED_MODELS, in_place=True)
    check_args(parser, args)
    return args


def _resume_args(parser: argparse.ArgumentParser, given: dict) -> Args:
    """The run's recorded settings, checked against its last checkpoint and the new total."""
    run = given["resume"]
    others = sorted("--" + k.replace("_", "-") for k in given if k not in RESUME_FLAGS)
    if others:
        parser.error(f"--resume continues the run's recorded settings; {', '.join(others)} cannot be given with it "
                     "(start a new run with --init-model to change them)")
    if not os.path.isdir(run):
        parser.error(f"--resume {run!r}: no such run folder")
    ckpt = last_checkpoint(run)
    if ckpt is None:
        parser.error(f"--resume {run!r}: no checkpoint (ppo_<steps>_steps.zip) under {checkpoint_dir(run)!r}")
    recorded = None
    for name in (os.path.join("runs", "args.json"), "train.json"):  # train.json: a finished run from before args.json
        try:
            with open(os.path.join(run, name)) as fh:
                recorded = json.load(fh)["args"]
            break
        except (OSError, ValueError, KeyError, TypeError):
            continue
    if not isinstance(recorded, dict):
        parser.error(f"--resume {run!r}: no run record (runs/args.json or train.json) in the folder")
    known = {f.name for f in dataclasses.fields(Args)}
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in recorded.items() if k in known}
    try:
        args = Args(**values)
    except TypeError as err:
        parser.error(f"--resume {run!r}: unreadable run record: {err}")
    if args.normalize_reward and not os.path.isfile(ckpt.vecnormalize):
        parser.error(f"--resume {run!r}: checkpoint {ckpt.model!r} has no VecNormalize statistics beside it "
                     f"({os.path.basename(ckpt.vecnormalize)})")
    total = given.get("total_timesteps", args.total_timesteps)
    if total < args.total_timesteps:
        parser.error(f"--total-timesteps {total} is below the run's recorded {args.total_timesteps}; "
                     "a resumed run goes on to that total or a larger one")
    if ckpt.timesteps >= total:
        parser.error(f"--resume {run!r}: the run is finished at {ckpt.timesteps} steps (--total-timesteps {total}); "
                     "pass a larger --total-timesteps to continue it")
    shipped_root = os.path.realpath(SHIPPED_MODELS)
    shipped = os.path.commonpath([os.path.realpath(run), shipped_root]) == shipped_root
    if shipped and not given.get("force", False):
        parser.error(f"--resume {run!r} holds a shipped model; pass --force to replace it")
    cli.check_out_folder(parser, run, True, flag="--resume", in_place=True)  # writable
    return dataclasses.replace(args, out=run, resume=run, total_timesteps=total,
                               progress_bar=given.get("progress_bar", args.progress_bar),
                               subproc=given.get("subproc", args.subproc))


def check_args(parser: argparse.ArgumentParser, args: Args) -> None:
    """What the ranges above cannot say: the env id, the env's own limits, the model to continue."""
    import gymnasium as gym

    import bauv_gym  # noqa: F401

    env_ids = sorted(k for k in gym.registry if k.startswith("BAUV"))
    if args.env_id not in env_ids:
        parser.error(f"--env-id {args.env_id!r} is not a BAUV env; choose one of {env_ids}")
    if args.n_steps * args.n_envs < 2:
        parser.error(f"--n-steps {args.n_steps} x --n-envs {args.n_envs} must be >= 2 (one rollout, SB3)")
    if args.init_model and not args.resume and not os.path.isfile(args.init_model):
        parser.error(f"--init-model {args.init_model!r}: no such file")
    for f in args.fin_frequencies:
        try:
            make_agent_env(args.env_id, args, f).close()
        except ValueError as err:
            parser.error(f"--env-id {args.env_id} at --fin-frequencies {f:g}: {err}")


def terminal_penalty(args: Args) -> float:
    """Learner reward on termination. Default: the discounted value of paying the env's largest
    cost rate forever, so ending an episode never beats staying in it (a fixed small penalty taught
    early agents to crash on purpose)."""
    if args.terminal_penalty is not None:
        return float(args.terminal_penalty)
    from bauv_gym.envs import COST_CAP

    worst_rate = COST_CAP if args.reward_kind == "env" else float(np.sqrt(COST_CAP))
    return -args.reward_scale * worst_rate / (1.0 - args.gamma)


def make_agent_env(env_id: str, args: Args, fin_frequency: float, **env_kwargs):
    import gymnasium as gym

    import bauv_gym  # noqa: F401  (registers the ids in subprocesses)

    from .wrappers import AgentEnv

    env = gym.make(env_id, observation="state", fin_frequency=fin_frequency, fin_uncertainty=args.fin_uncertainty,
                   episode_duration=args.episode_duration, **env_kwargs)
    return AgentEnv(env, repeat=args.repeat, bias_limit=args.bias_limit, reward_scale=args.reward_scale,
                    terminal_penalty=terminal_penalty(args), reward_kind=args.reward_kind)


def _env_factory(env_id: str, args: Args, fin_frequency: float):
    def thunk():
        from stable_baselines3.common.monitor import Monitor

        return Monitor(make_agent_env(env_id, args, fin_frequency))

    return thunk


def plot_curve(evaluations_npz: str, png: str, title: str) -> None:
    from .curves import save_return_curve

    data = np.load(evaluations_npz)
    steps, results = data["timesteps"], data["results"]
    save_return_curve(steps, results.mean(axis=1), png, title, "evaluation return (learner reward)",
                      band=(results.min(axis=1), results.max(axis=1)))


def save_checkpoint(model, folder: str) -> Checkpoint:
    """The model and its VecNormalize statistics at the current step, each written atomically, the
    statistics first: a model file whose statistics are missing never counts as a checkpoint."""
    ckpt = _checkpoint_at(folder, int(model.num_timesteps))
    normalize = model.get_vec_normalize_env()
    if normalize is not None:
        with atomic.atomic_path(ckpt.vecnormalize) as tmp:
            normalize.save(tmp)
    with atomic.atomic_path(ckpt.model) as tmp:
        model.save(tmp)
    return ckpt


def _checkpoint_callback(save_freq: int, folder: str):
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoints(BaseCallback):
        """Like SB3's CheckpointCallback (same file names), with the statistics and atomic writes."""

        def _on_step(self) -> bool:
            if self.n_calls % save_freq == 0:
                save_checkpoint(self.model, folder)
            return True

    return Checkpoints()


def _restore_evaluations(callback, evaluations_npz: str, up_to: int) -> None:
    """Seed the EvalCallback with the run's history up to the checkpoint, so it appends to it (an
    evaluation after the checkpoint is dropped: it is run again, and the record stays in order)."""
    if not os.path.exists(evaluations_npz):
        return
    data = np.load(evaluations_npz)
    keep = data["timesteps"] <= up_to
    callback.evaluations_timesteps = data["timesteps"][keep].tolist()
    callback.evaluations_results = data["results"][keep].tolist()
    callback.evaluations_length = data["ep_lengths"][keep].tolist()
    if "successes" in data:
        callback.evaluations_successes = data["successes"][keep].tolist()
    if not keep.all():  # the file too: a resumed part may end before its first evaluation
        with atomic.atomic_path(evaluations_npz) as tmp:
            np.savez(tmp, **{key: data[key][keep] for key in data.files})
    if callback.evaluations_results:
        means = np.mean(callback.evaluations_results, axis=1)
        callback.best_mean_reward, callback.last_mean_reward = float(means.max()), float(means[-1])


def train(args: Args) -> dict:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    os.makedirs(args.out, exist_ok=True)
    torch.set_num_threads(1)
    runs = os.path.join(args.out, "runs")
    ckpt = last_checkpoint(args.out) if args.resume else None
    if args.resume and ckpt is None:  # parse_args checked it; the folder changed since
        raise FileNotFoundError(f"--resume {args.out!r}: no checkpoint under {checkpoint_dir(args.out)!r}")
    start_step = ckpt.timesteps if ckpt else 0
    seed = args.seed + start_step  # a resumed run sees new episodes, reproducibly
    command = "python -m agents.train " + " ".join(sys.argv[1:])
    atomic.write_json(os.path.join(runs, "args.json"), {"command": command, "args": dataclasses.asdict(args)})
    thunks = [_env_factory(args.env_id, args, args.fin_frequencies[i % len(args.fin_frequencies)])
              for i in range(args.n_envs)]
    vec_cls = SubprocVecEnv if (args.subproc and args.n_envs > 1) else DummyVecEnv
    venv = vec_cls(thunks)
    venv.seed(seed)
    if args.normalize_reward and ckpt:
        venv = VecNormalize.load(ckpt.vecnormalize, venv)
        venv.training = True
    elif args.normalize_reward:
        venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=args.gamma)
    eval_env = DummyVecEnv([_env_factory(args.env_id, args, args.fin_frequencies[-1])])
    eval_env.seed(seed + 10_000)
    if args.normalize_reward:  # EvalCallback syncs wrappers; the eval env reports raw learner rewards
        eval_env = VecNormalize(eval_env, norm_obs=False, norm_reward=False, training=False)
    evaluation = EvalCallback(eval_env, n_eval_episodes=args.n_eval_episodes, eval_freq=max(args.eval_freq // args.n_envs, 1),
                              log_path=runs, best_model_save_path=None, deterministic=True, verbose=0)
    checkpoints = _checkpoint_callback(max(args.checkpoint_freq // args.n_envs, 1), checkpoint_dir(args.out))
    callbacks = [evaluation, checkpoints]
    if ckpt:
        model = PPO.load(ckpt.model, env=venv, device="cpu", tensorboard_log=runs)
        model.set_random_seed(seed)
        _restore_evaluations(evaluation, os.path.join(runs, "evaluations.npz"), up_to=start_step)
        for callback in callbacks:  # evaluate and save at the same steps as an uninterrupted run
            callback.n_calls = start_step // args.n_envs
    elif args.init_model:
        model = PPO.load(args.init_model, env=venv, device="cpu", tensorboard_log=runs,
                         custom_objects={"learning_rate": args.learning_rate, "clip_range": args.clip_range,
                                         "ent_coef": args.ent_coef, "gamma": args.gamma, "n_steps": args.n_steps})
    else:
        model = PPO(
            "MlpPolicy", venv, learning_rate=args.learning_rate, n_steps=args.n_steps, batch_size=args.batch_size,
            n_epochs=args.n_epochs, gamma=args.gamma, gae_lambda=args.gae_lambda, clip_range=args.clip_range,
            ent_coef=args.ent_coef, seed=args.seed, verbose=0, tensorboard_log=runs, device="cpu",
            use_sde=args.use_sde, sde_sample_freq=args.sde_sample_freq,
            policy_kwargs={"net_arch": list(args.net_arch), "log_std_init": args.log_std_init},
        )
    start = time.perf_counter()
    # reset_num_timesteps=False counts total_timesteps on top of the loaded step count
    budget = args.total_timesteps - start_step if ckpt else args.total_timesteps
    model.learn(total_timesteps=budget, callback=callbacks, progress_bar=args.progress_bar,
                reset_num_timesteps=not (args.init_model or ckpt))
    wall = time.perf_counter() - start
    save_checkpoint(model, checkpoint_dir(args.out))  # the final state, so a larger total can resume it
    with atomic.atomic_path(os.path.join(args.out, "model.zip")) as tmp:
        model.save(tmp)
    venv.close()
    record = {
        "command": command,
        "args": dataclasses.asdict(args),
        "wall_time_s": wall,
        "timesteps": int(model.num_timesteps),
    }
    if ckpt:
        record["resumed_from"] = {"checkpoint": os.path.relpath(ckpt.model, args.out), "timesteps": start_step}
    evaluations = os.path.join(runs, "evaluations.npz")
    if os.path.exists(evaluations):
        plot_curve(evaluations, os.path.join(args.out, "curve.png"), f"PPO on {args.env_id}")
        data = np.load(evaluations)
        record["eval_curve"] = {"timesteps": data["timesteps"].tolist(), "mean_return": data["results"].mean(axis=1).tolist()}
    atomic.write_json(os.path.join(args.out, "train.json"), record)
    return record


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    record = train(args)
    print(f"trained {record['timesteps']} steps in {record['wall_time_s']:.1f} s -> {args.out}/model.zip")


if __name__ == "__main__":
    cli.run_main(main, "agents.train")
