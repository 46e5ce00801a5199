"""Same-reward comparison of every controller and agent under +-25 % fin uncertainty.

    python -m benchmarks.compare --out results/compare

Every policy runs on the same env configuration, seeds and randomisation draws: per env
(BAUVDive-v0, BAUVYaw-v0) and fin frequency (6, 8 Hz), three fixed cases (fin scale 0.75, 1.0,
1.25 at the set point of `FIXED_TARGETS`) and `--draws` random cases (set point and fin scale
drawn by the env from the seed). Writes compare.md, compare.csv (one row per episode),
compare.json (settings, git commit, aggregates, episodes), rms_steady.png and trajectories.png.

The run is written into a new folder beside --out and swapped in whole once complete: an
interrupted run leaves the previous one untouched, never new tables next to old figures. The
default folder (results/compare, the target of `make benchmark`) is replaced on every run; any
other non-empty --out needs --force. Arguments are checked before any episode (exit status 2),
and a run in which no episode could run writes nothing and exits 1.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
import multiprocessing as mp
import os
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

from . import atomic, cli
from bauv_gym.evaluation import episode_metrics, run_episode

ENV_IDS = ("BAUVDive-v0", "BAUVYaw-v0")
FIXED_TARGETS = {"BAUVDive-v0": 2.0, "BAUVYaw-v0": math.radians(25.0)}  # sec. 6.4 depth, sec. 3.3/5.3 heading
FIXED_SCALES = (0.75, 1.0, 1.25)
MODEL_DIRS = {"BAUVDive-v0": "dive", "BAUVYaw-v0": "yaw"}  # under --models
METRICS = ("return", "rms_error", "rms_error_steady", "max_abs_error_steady", "settling_time_2pct", "overshoot_pct",
           "max_abs_beta", "integral_beta_sq", "failed", "reached_5pct")


@dataclass(frozen=True)
class PolicySpec:
    label: str
    controller: str  # baselines name, or "ppo"
    design: tuple[tuple[str, object], ...] = ()
    env_ids: tuple[str, ...] = ENV_IDS


POLICIES = (
    PolicySpec("zero", "zero"),
    PolicySpec("adaptive-yaw (ch3)", "adaptive-yaw", env_ids=("BAUVYaw-v0",)),
    PolicySpec("servo k=0 (ch4/5)", "servo", (("k", 0),)),
    PolicySpec("servo k=2 (ch4/5)", "servo", (("k", 2),)),
    PolicySpec("adaptive-dive (ch6)", "adaptive-dive", env_ids=("BAUVDive-v0",)),
    PolicySpec("ppo", "ppo"),
)


@dataclass(frozen=True)
class Case:
    env_id: str
    fin_frequency: float
    name: str
    seed: int
    options: tuple[tuple[str, float], ...]
    env_kwargs: tuple[tuple[str, float], ...] = ()


def build_cases(draws: int, frequencies: tuple[float, ...], seed: int, env_kwargs: dict | None = None) -> list[Case]:
    extra = tuple(sorted((env_kwargs or {}).items()))
    cases = []
    for env_id in ENV_IDS:
        for f in frequencies:
            for i, scale in enumerate(FIXED_SCALES):
                cases.append(Case(env_id, f, f"scale {scale}", seed + i,
                                  (("target", FIXED_TARGETS[env_id]), ("fin_scale", scale)), extra))
            for i in range(draws):
                cases.append(Case(env_id, f, f"draw {i}", seed + 100 + i, (), extra))
    return cases


_POLICY_CACHE: dict = {}


def make_policy(spec: PolicySpec, env, models_dir: str):
    """The policy for `env` (cached per process); raises ValueError when not available."""
    base = env.unwrapped
    key = (spec, base.spec.id if base.spec else base.spec_plane.name, base.fin_frequency)
    if key not in _POLICY_CACHE:
        if spec.controller == "ppo":
            from agents.policy import PPOPolicy

            path = os.path.join(models_dir, MODEL_DIRS[key[1]], "model.zip")
            _POLICY_CACHE[key] = PPOPolicy(env, model_path=path)
        else:
            from baselines import make_controller

            _POLICY_CACHE[key] = make_controller(spec.controller, env, **dict(spec.design))
    return _POLICY_CACHE[key]


def observation_mode(spec: PolicySpec) -> str:
    if spec.controller == "ppo":
        return "state"
    from baselines import controller_class

    return controller_class(spec.controller).observation_mode


def run_job(job: tuple[PolicySpec, Case, bool, str]) -> dict:
    import gymnasium as gym

    import bauv_gym  # noqa: F401

    spec, case, keep, models_dir = job
    row = {"env_id": case.env_id, "fin_frequency": case.fin_frequency, "case": case.name, "seed": case.seed,
           "policy": spec.label}
    try:
        env = gym.make(case.env_id, fin_frequency=case.fin_frequency, observation=observation_mode(spec),
                       **dict(case.env_kwargs))
        policy = make_policy(spec, env, models_dir)
    except (ValueError, FileNotFoundError, ImportError) as err:
        return dict(row, unavailable=str(err))
    traj = run_episode(env, policy, seed=case.seed, options=dict(case.options) or None)
    base = env.unwrapped
    row.update(target=traj.target, fin_scale=float(np.mean(traj.fin_scale)), observes=policy.observes)
    row.update(episode_metrics(traj, base.spec_plane.name, base.control_period, base.episode_duration))
    if keep:
        row["trajectory"] = {"t": traj.t[::4].tolist(), "output": traj.output[::4].tolist(),
                             "reference": traj.reference[::4].tolist(), "beta": traj.beta[::4].tolist()}
    return row


def aggregate(rows: list[dict]) -> list[dict]:
    out = []
    keys = sorted({(r["env_id"], r["policy"]) for r in rows if "unavailable" not in r},
                  key=lambda k: (k[0], [p.label for p in POLICIES].index(k[1])))
    for env_id, label in keys:
        sel = [r for r in rows if r["env_id"] == env_id and r["policy"] == label and "unavailable" not in r]
        agg = {"env_id": env_id, "policy": label, "episodes": len(sel), "observes": sel[0]["observes"]}
        for m in METRICS:
            vals = np.array([r[m] for r in sel], dtype=float)
            finite = vals[np.isfinite(vals)]
            agg[f"{m}_mean"] = float(finite.mean()) if finite.size else float("nan")
            agg[f"{m}_std"] = float(finite.std()) if finite.size else float("nan")
            agg[f"{m}_median"] = float(np.median(finite)) if finite.size else float("nan")
        out.append(agg)
    return out


def _fmt(x: float, digits: int = 3) -> str:
    return "-" if not np.isfinite(x) else f"{x:.{digits}g}"


def markdown(aggs: list[dict], rows: list[dict], settings: dict) -> str:
    buf = io.StringIO()
    buf.write("# Same-reward comparison (`python -m benchmarks.compare`)\n\n")
    buf.write(f"Commit `{settings['git_commit']}`; fin frequencies {settings['fin_frequencies']} Hz; per env and "
              f"frequency: fin scales {list(FIXED_SCALES)} at the fixed set point and {settings['draws']} random draws "
              f"(set point and fin scale, fin_uncertainty 0.25). Steady state: last 20 s. Errors in m (dive) / deg (yaw).\n\n")
    for env_id in ENV_IDS:
        sel = [a for a in aggs if a["env_id"] == env_id]
        if not sel:
            continue
        to_unit = 1.0 if env_id == "BAUVDive-v0" else math.degrees(1.0)
        buf.write(f"## {env_id}\n\n")
        buf.write("| policy | episodes | return mean (std) | RMS error | RMS error, steady | max steady abs error | "
                  "settling 2 % (s, median) | overshoot % (median) | max abs beta (deg) | int beta^2 dt | failures | reached 5 % |\n")
        buf.write("|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for a in sel:
            buf.write(
                f"| {a['policy']} | {a['episodes']} | {a['return_mean']:.2f} ({a['return_std']:.2f}) | "
                f"{_fmt(a['rms_error_mean'] * to_unit)} | {_fmt(a['rms_error_steady_mean'] * to_unit)} | "
                f"{_fmt(a['max_abs_error_steady_mean'] * to_unit)} | {_fmt(a['settling_time_2pct_median'])} | "
                f"{_fmt(a['overshoot_pct_median'])} | {_fmt(math.degrees(a['max_abs_beta_mean']))} | "
                f"{_fmt(a['integral_beta_sq_mean'])} | {a['failed_mean'] * 100:.0f} % | {a['reached_5pct_mean'] * 100:.0f} % |\n"
            )
        baselines = [a for a in sel if a["policy"] not in ("ppo", "zero") and a["failed_mean"] == 0
                     and np.isfinite(a["rms_error_steady_mean"])]
        ppo = [a for a in sel if a["policy"] == "ppo"]
        if baselines and ppo:
            best = min(baselines, key=lambda a: a["rms_error_steady_mean"])
            ratio = ppo[0]["rms_error_steady_mean"] / best["rms_error_steady_mean"]
            buf.write(f"\nPPO steady-state RMS error / best baseline's ({best['policy']}, no failures): **{ratio:.3g}**\n")
        buf.write("\nWhat each policy observes:\n\n")
        for a in sel:
            buf.write(f"- {a['policy']}: {a['observes']}\n")
        buf.write("\n")
    missing = sorted({(r["policy"], r["env_id"], r["unavailable"]) for r in rows if "unavailable" in r})
    if missing:
        buf.write("Not run (unavailable):\n\n")
        for label, env_id, why in missing:
            buf.write(f"- {label} on {env_id}: {why}\n")
    return buf.getvalue()


def plots(rows: list[dict], out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [p.label for p in POLICIES]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, env_id in zip(axes, ENV_IDS):
        to_unit = 1.0 if env_id == "BAUVDive-v0" else math.degrees(1.0)
        data, names = [], []
        for label in labels:
            vals = [r["rms_error_steady"] * to_unit for r in rows
                    if r["env_id"] == env_id and r["policy"] == label and "unavailable" not in r
                    and np.isfinite(r["rms_error_steady"])]
            if vals:
                data.append(vals)
                names.append(label)
        if data:
            ax.boxplot(data, showfliers=True)
            ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right")
        ax.set_yscale("log")
        ax.set_title(f"{env_id}: steady-state RMS error ({'m' if to_unit == 1 else 'deg'})")
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    atomic.save_figure(fig, os.path.join(out, "rms_steady.png"), dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for col, env_id in enumerate(ENV_IDS):
        to_unit = 1.0 if env_id == "BAUVDive-v0" else math.degrees(1.0)
        ref_drawn = False
        for r in rows:
            if r["env_id"] != env_id or "trajectory" not in r:
                continue
            tr = r["trajectory"]
            if not ref_drawn:
                axes[0, col].plot(tr["t"], np.asarray(tr["reference"]) * to_unit, "k--", label="reference")
                ref_drawn = True
            axes[0, col].plot(tr["t"], np.asarray(tr["output"]) * to_unit, label=r["policy"])
            axes[1, col].plot(tr["t"], np.degrees(tr["beta"]), label=r["policy"], lw=0.6)
        axes[0, col].set_title(f"{env_id}, 8 Hz, fin scale 1.0")
        axes[0, col].set_ylabel("depth (m)" if to_unit == 1 else "yaw (deg)")
        axes[1, col].set_ylabel("bias angle (deg)")
        axes[1, col].set_xlabel("time (s)")
        axes[0, col].legend(fontsize=7)
    fig.tight_layout()
    atomic.save_figure(fig, os.path.join(out, "trajectories.png"), dpi=100)
    plt.close(fig)


def git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


DEFAULT_OUT = "results/compare"
MAX_FIN_FREQUENCY = 20.0  # Hz; the thesis runs 6 and 8 Hz: a CLI sanity bound, not a model limit


def _policy_name(text: str) -> str:
    valid = list(dict.fromkeys([p.label for p in POLICIES] + [p.controller for p in POLICIES]))
    if text not in valid:
        raise argparse.ArgumentTypeError(f"{text!r} is not a policy; choose labels or controllers from {valid}")
    return text


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=DEFAULT_OUT,
                        help=f"results folder (default {DEFAULT_OUT}). The run is written to a new folder beside it "
                             "and swapped in when complete, so an interrupted run leaves the previous one whole. "
                             f"A non-empty folder other than {DEFAULT_OUT} (which `make benchmark` re-writes) is "
                             "replaced only with --force")
    parser.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    parser.add_argument("--draws", type=cli.number(0, integer=True), default=20, help="random cases per env and frequency, >= 0")
    parser.add_argument("--fin-frequencies", type=cli.number(0, MAX_FIN_FREQUENCY, low_open=True), nargs="+",
                        default=[6.0, 8.0], help=f"Hz, each in (0, {MAX_FIN_FREQUENCY:g}]")
    parser.add_argument("--seed", type=cli.number(0, 2**31 - 1, integer=True), default=2009)
    parser.add_argument("--workers", type=cli.number(1, integer=True), default=min(2, os.cpu_count() or 1))
    parser.add_argument("--policies", type=_policy_name, nargs="+", default=None, help="subset of policy labels or controller names")
    parser.add_argument("--models", default="agents/models", help="folder with dive/ and yaw/ PPO models")
    parser.add_argument("--episode-duration", type=cli.number(0, low_open=True), default=None,
                        help="seconds, > 0 (default: the env's 60 s)")
    args = parser.parse_args(argv)
    cli.check_out_folder(parser, args.out, args.force, default=DEFAULT_OUT)
    _check_env_settings(parser, args)
    return args


def _check_env_settings(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Build each env configuration once here, so that a setting the env refuses fails before any episode."""
    import gymnasium as gym

    import bauv_gym  # noqa: F401

    kwargs = {} if args.episode_duration is None else {"episode_duration": args.episode_duration}
    for env_id in ENV_IDS:
        for f in args.fin_frequencies:
            try:
                gym.make(env_id, fin_frequency=f, **kwargs).close()
            except ValueError as err:
                parser.error(f"{env_id} with --fin-frequencies {f:g}"
                             + ("" if args.episode_duration is None else f" --episode-duration {args.episode_duration:g}")
                             + f": {err}")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    specs = [p for p in POLICIES if args.policies is None or p.label in args.policies or p.controller in args.policies]
    env_kwargs = {} if args.episode_duration is None else {"episode_duration": args.episode_duration}
    cases = build_cases(args.draws, tuple(args.fin_frequencies), args.seed, env_kwargs)
    jobs = [(s, c, (c.fin_frequency == max(args.fin_frequencies) and c.name == "scale 1.0"), args.models)
            for c in cases for s in specs if c.env_id in s.env_ids]
    from tqdm import tqdm

    start = time.perf_counter()
    ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    rows: list[dict] = []
    with ctx.Pool(args.workers) as pool:
        for row in tqdm(pool.imap_unordered(run_job, jobs, chunksize=1), total=len(jobs), desc="episodes"):
            rows.append(row)
    wall = time.perf_counter() - start
    if not any("unavailable" not in r for r in rows):
        why = sorted({f"{r['policy']} on {r['env_id']}: {r['unavailable']}" for r in rows})
        print("benchmarks.compare: no episode ran, nothing written (" + "; ".join(why) + ")", file=sys.stderr)
        return 1
    rows.sort(key=lambda r: (r["env_id"], r["fin_frequency"], r["seed"], [p.label for p in POLICIES].index(r["policy"])))
    aggs = aggregate(rows)
    settings = {"git_commit": git_commit(), "draws": args.draws, "fin_frequencies": args.fin_frequencies,
                "seed": args.seed, "env_kwargs": env_kwargs, "models": args.models, "fixed_scales": FIXED_SCALES, "fixed_targets": FIXED_TARGETS,
                "policies": [dataclasses.asdict(s) for s in specs], "wall_time_s": wall,
                "command": "python -m benchmarks.compare " + " ".join(argv if argv is not None else sys.argv[1:])}
    text = markdown(aggs, rows, settings)
    with atomic.atomic_folder(args.out) as work:  # tables and figures of one run, swapped in together
        with open(os.path.join(work, "compare.md"), "w") as fh:
            fh.write(text)
        episodes = [{k: v for k, v in r.items() if k != "trajectory"} for r in rows]
        with open(os.path.join(work, "compare.json"), "w") as fh:
            json.dump({"settings": settings, "aggregates": aggs, "episodes": episodes}, fh, indent=1, default=float)
        fieldnames = sorted({k for r in episodes for k in r})
        with open(os.path.join(work, "compare.csv"), "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=fieldnames)
            writer.writeheader()
            writer.writerows(episodes)
        plots(rows, work)
    print(text)
    print(f"{len(rows)} episodes in {wall:.0f} s -> {args.out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
