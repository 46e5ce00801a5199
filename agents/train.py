"""Train PPO (stable-baselines3) on a randomised BAUV env.

    python -m agents.train --env-id BAUVDive-v0 --total-timesteps 300000 --out agents/models/dive

Writes `<out>/model.zip` (the policy), `<out>/train.json` (command, settings, wall time),
`<out>/curve.png` (evaluation return against steps), TensorBoard logs and checkpoints under
`<out>/runs/`.

Every argument is checked before training starts (exit status 2 with the valid range). Training
writes into --out in place: a non-empty --out, and anything under the shipped agents/models/, is
written only with --force. Boolean flags take true/false, 1/0 or yes/no.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from benchmarks import atomic, cli


@dataclass
class Args:
    env_id: str = "BAUVDive-v0"
    total_timesteps: int = 300_000
    seed: int = 0
    n_envs: int = 2
    subproc: bool = True  # SubprocVecEnv (one process per env) instead of DummyVecEnv
    out: str = "agents/models/dive"
    # agent view (agents/features.py, agents/wrappers.py)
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


def parse_args(argv: list[str] | None = None) -> Args:
    """Parse and check every argument here, in the parent: workers would hide the errors."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        if isinstance(default, bool):
            parser.add_argument(flag, type=cli.boolean, default=default, metavar="{true,false}")
        elif isinstance(default, tuple):
            parser.add_argument(flag, type=ARG_TYPES[f.name], nargs="+", default=default)
        elif f.name in CHOICES:
            parser.add_argument(flag, choices=CHOICES[f.name], default=default)
        else:
            parser.add_argument(flag, type=ARG_TYPES.get(f.name, str), default=default)
    parser.add_argument("--force", action="store_true",
                        help="write into a non-empty --out (required for the shipped models under agents/models/)")
    ns = parser.parse_args(argv)
    values = {f.name: getattr(ns, f.name) for f in dataclasses.fields(Args)}
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    args = Args(**values)
    cli.check_out_folder(parser, args.out, ns.force, protected=SHIPPED_MODELS, in_place=True)
    check_args(parser, args)
    return args


def check_args(parser: argparse.ArgumentParser, args: Args) -> None:
    """What the ranges above cannot say: the env id, the env's own limits, the model to continue."""
    import gymnasium as gym

    import bauv_gym  # noqa: F401

    env_ids = sorted(k for k in gym.registry if k.startswith("BAUV"))
    if args.env_id not in env_ids:
        parser.error(f"--env-id {args.env_id!r} is not a BAUV env; choose one of {env_ids}")
    if args.n_steps * args.n_envs < 2:
        parser.error(f"--n-steps {args.n_steps} x --n-envs {args.n_envs} must be >= 2 (one rollout, SB3)")
    if args.init_model and not os.path.isfile(args.init_model):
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = np.load(evaluations_npz)
    steps, results = data["timesteps"], data["results"]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(steps, results.mean(axis=1), marker="o")
    ax.fill_between(steps, results.min(axis=1), results.max(axis=1), alpha=0.3)
    ax.set_xlabel("learner steps")
    ax.set_ylabel("evaluation return (learner reward)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    atomic.save_figure(fig, png, dpi=100)
    plt.close(fig)


def train(args: Args) -> dict:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    os.makedirs(args.out, exist_ok=True)
    torch.set_num_threads(1)
    thunks = [_env_factory(args.env_id, args, args.fin_frequencies[i % len(args.fin_frequencies)])
              for i in range(args.n_envs)]
    vec_cls = SubprocVecEnv if (args.subproc and args.n_envs > 1) else DummyVecEnv
    venv = vec_cls(thunks)
    venv.seed(args.seed)
    if args.normalize_reward:
        venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=args.gamma)
    eval_env = DummyVecEnv([_env_factory(args.env_id, args, args.fin_frequencies[-1])])
    eval_env.seed(args.seed + 10_000)
    if args.normalize_reward:  # EvalCallback syncs wrappers; the eval env reports raw learner rewards
        eval_env = VecNormalize(eval_env, norm_obs=False, norm_reward=False, training=False)
    runs = os.path.join(args.out, "runs")
    callbacks = [
        EvalCallback(eval_env, n_eval_episodes=args.n_eval_episodes, eval_freq=max(args.eval_freq // args.n_envs, 1),
                     log_path=runs, best_model_save_path=None, deterministic=True, verbose=0),
        CheckpointCallback(save_freq=max(args.checkpoint_freq // args.n_envs, 1), save_path=os.path.join(runs, "checkpoints"),
                           name_prefix="ppo"),
    ]
    if args.init_model:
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
    model.learn(total_timesteps=args.total_timesteps, callback=callbacks, progress_bar=args.progress_bar,
                reset_num_timesteps=not args.init_model)
    wall = time.perf_counter() - start
    with atomic.atomic_path(os.path.join(args.out, "model.zip")) as tmp:
        model.save(tmp)
    venv.close()
    record = {
        "command": "python -m agents.train " + " ".join(sys.argv[1:]),
        "args": dataclasses.asdict(args),
        "wall_time_s": wall,
        "timesteps": int(model.num_timesteps),
    }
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
    main()
