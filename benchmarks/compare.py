"""Same-reward comparison of every controller and agent on three tracks, with confidence intervals.

    python -m benchmarks.compare --out results/compare                 # make benchmark: all tracks
    python -m benchmarks.compare --track held-out --out results/compare-held-out --force
    python -m benchmarks.compare --write-docs                          # also docs/results/compare.md + summary.md

Tracks (agents/tracks.py): nominal (the conditions PPO trained on; the pre-v2 cases plus more
draws), held-out (fin 5/7/10 Hz, fin scale 0.6/1.4, per-coefficient extremes, start offsets,
edge and small set points, fin set sec6.4; seeds disjoint from training and validation) and
realistic (`realism="realistic"`). Every policy runs the same cases, seeds and draws within a
track; >= 100 episodes per (policy, plane, track) by default. Per metric: mean and median with 95 %
bootstrap CIs; failure rate with a Wilson 95 % interval; CVaR of the worst 10 % steady RMS errors;
a ranking per track by return and by steady RMS that says where CIs overlap. A multi-seed agent
(`ppo`: agents/models/{dive,yaw}, agents.train's staged PPO over 5 training seeds; `ppo-rl`:
agents/models/{dive,yaw}-rl, stock PPO over 5 training seeds) runs every case with every seed's model:
its per-episode row is the shipped (median) seed's episodes, and a table per track gives the
interquartile mean over seeds with rliable's 95 % stratified-bootstrap CI (agents.aggregate).

Writes compare.md, compare.csv (one row per episode), compare.json (settings, git commit, seeds,
aggregates, episodes) and figures (precision_effort.png, rms_steady.png, trajectories*.png).
The run is written into a new folder beside --out and swapped in whole once complete: an
interrupted run leaves the previous one untouched. The default folder (results/compare) is
replaced on every run; any other non-empty --out needs --force. Arguments are checked before any
episode (exit status 2), and a run in which no episode could run writes nothing and exits 1.
"""

from __future__ import annotations

import os

# one BLAS thread per process (an explicit setting wins): the workers already use both cores, and on a
# loaded machine OpenBLAS's spinning worker threads multiply the time of the small dense solves
# (the MPC oracle's per-episode design: 6 ms single-threaded, 190 ms at load average 6; mpc_check)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import dataclasses  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing as mp  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from bauv_gym.envs import MAX_FIN_RIPPLE_SCALE  # noqa: E402
from bauv_gym.evaluation import effort_metrics, episode_metrics, run_episode  # noqa: E402

from agents import atomic, cli, tracks  # noqa: E402
from agents.policy_table import (POLICIES, POLICY_ORDER, SEED_AGENT_TRAINING, SEED_AGENTS, TUNED_FOR,  # noqa: E402
                                 PolicySpec, design_of, observation_mode)
from agents.tracks import ENV_IDS, TRACKS  # noqa: E402

from .compare_report import (DOCS_PATH, FIGURES_DIR, SUMMARY_PATH, aggregate, markdown, plots_for,  # noqa: E402
                             seed_aggregate, summary_section, write_summary_section)

_POLICY_CACHE: dict = {}


def make_policy(spec: PolicySpec, env, case: tracks.Case, models_dir: str):
    """The policy designed for `env` (cached per process and env configuration); ValueError when not available."""
    key = (spec, case.env_id, case.fin_frequency, case.env_kwargs, TUNED_FOR[case.track] if spec.tuned_row else None)
    if key not in _POLICY_CACHE:
        if spec.controller in SEED_AGENTS:
            from agents import load_policy
            from agents.seeds import seed_models

            models = seed_models(os.path.join(models_dir, SEED_AGENTS[spec.controller][case.env_id]))
            if spec.train_seed not in models:
                raise ValueError(f"training seed {spec.train_seed} is not among {sorted(models)}")
            _POLICY_CACHE[key] = load_policy(models[spec.train_seed], env)
        else:
            from baselines import make_controller

            _POLICY_CACHE[key] = make_controller(spec.controller, env, **design_of(spec, case))
    return _POLICY_CACHE[key]


def _make_env(case: tracks.Case, mode: str, num_envs: int | None = None):
    """The single env of `case` (num_envs None) or its native vector env of `num_envs` vehicles."""
    import gymnasium as gym

    import bauv_gym  # noqa: F401

    kwargs = dict(fin_frequency=case.fin_frequency, observation=mode, **dict(case.env_kwargs))
    return gym.make(case.env_id, **kwargs) if num_envs is None else gym.make_vec(case.env_id, num_envs=num_envs, **kwargs)


def per_seed(spec: PolicySpec, env_id: str, models_dir: str) -> list[PolicySpec]:
    """`spec`, or for a multi-seed agent one spec per training seed found under `models_dir` (none
    found: `spec` itself, whose job then reports the agent unavailable)."""
    if not spec.seeds:
        return [spec]
    from agents.seeds import seed_models

    try:
        return [dataclasses.replace(spec, train_seed=k) for k in seed_models(os.path.join(models_dir, SEED_AGENTS[spec.controller][env_id]))]
    except ValueError:
        return [spec]


def group_cases(cases: list[tracks.Case]) -> list[list[tracks.Case]]:
    """Cases of one track that share one env configuration (env id, fin frequency, env kwargs): one vector env each."""
    groups: dict[tuple, list[tracks.Case]] = {}
    for case in cases:
        groups.setdefault((case.track, case.env_id, case.fin_frequency, case.env_kwargs), []).append(case)
    return list(groups.values())


def run_job(job: tuple[PolicySpec, list[tracks.Case], str, str]) -> list[dict]:
    """One policy on one group of cases: the batched driver (one vector env) or the single-env driver."""
    import warnings

    from bauv_gym.evaluation import run_episodes

    spec, cases, models_dir, driver = job
    first = cases[0]
    rows = [{"track": c.track, "env_id": c.env_id, "fin_frequency": c.fin_frequency, "case": c.name, "seed": c.seed,
             "policy": spec.label, "ranked": spec.ranked and c.track not in dict(spec.subset)} for c in cases]
    try:
        env = _make_env(first, observation_mode(spec))
        policy = make_policy(spec, env, first, models_dir)
        shipped = True
        if spec.seeds:  # which training seed; the shipped one's episodes are the agent's row in the tables
            from agents.seeds import shipped_seed

            shipped = spec.train_seed == shipped_seed(os.path.join(models_dir, SEED_AGENTS[spec.controller][first.env_id]))
            for row in rows:
                row.update(train_seed=spec.train_seed, shipped=shipped)
    except (ValueError, FileNotFoundError, ImportError) as err:
        return [dict(row, unavailable=str(err)) for row in rows]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the edge set points' "reference asks for ..." notes: recorded as results
        if driver == "batched":
            vector_env = _make_env(first, observation_mode(spec), num_envs=len(cases))
            batch = policy.batch(len(cases))
            trajectories = run_episodes(vector_env, batch, [c.seed for c in cases], [c.reset_options() for c in cases])
            solve_times = batch.solve_time_stats() if hasattr(batch, "solve_time_stats") else [None] * len(cases)
            vector_env.close()
        else:
            trajectories, solve_times = [], []
            for c in cases:
                trajectories.append(run_episode(env, policy, seed=c.seed, options=c.reset_options()))
                solve_times.append(policy.solve_time_stats() if hasattr(policy, "solve_time_stats") else None)
    base = env.unwrapped
    for row, case, traj, solve in zip(rows, cases, trajectories, solve_times):
        if solve is not None:  # the MPCs: per-step QP time of this episode (s -> ms)
            row.update({f"solve_{k}_ms": solve[k] * 1e3 for k in ("median", "p99", "cpu_median", "cpu_p99")},
                       solve_steps=solve["steps"], osqp_fraction=solve.get("osqp_fraction", float("nan")))
        observes = policy.observes + (f"; design tuned on the validation split of the {TUNED_FOR[case.track]} track "
                                      "(baselines/tuned.py)" if spec.tuned_row else "")
        if spec.seeds:
            observes += (f"; {SEED_AGENT_TRAINING[spec.controller]}, one model per training seed: the tables show the "
                         "shipped (median) seed's episodes, the IQM over seeds its own table")
        row.update(target=traj.target, fin_scale=float(np.mean(traj.fin_scale)), observes=observes)
        row.update(episode_metrics(traj, base.spec_plane.name, base.control_period, base.episode_duration))
        row.update(effort_metrics(traj, base.control_period, base.fin_frequency, base.episode_duration))
        if case.keep and shipped:
            row["trajectory"] = {"t": traj.t.tolist(), "output": traj.output.tolist(), "reference": traj.reference.tolist(),
                                 "beta": traj.fin_angle.tolist(), "fin_frequency": base.fin_frequency,
                                 "control_period": base.control_period, "case": case.name}
    env.close()
    return rows


def plots(rows: list[dict], out: str) -> None:
    """Every figure of the run (a module attribute, so tests can stub it)."""
    plots_for(rows, out, POLICY_ORDER)


NON_FINITE_NOTE = ("strict JSON has no NaN or Infinity: each non-finite number is written as null, and `non_finite` maps its "
                   "path to what it was (NaN: a metric with no value, e.g. the steady-state error of an episode that failed)")


def strict_json_text(data: dict, indent: int = 1) -> str:
    """`data` as strict JSON (allow_nan=False): NaN and +-inf become null, listed under a top-level "notes" entry."""
    found: dict[str, str] = {}

    def clean(value, path: str):
        if isinstance(value, dict):
            return {k: clean(v, f"{path}.{k}" if path else str(k)) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v, f"{path}[{i}]") for i, v in enumerate(value)]
        if isinstance(value, (np.ndarray, np.generic)):
            return clean(value.tolist(), path)
        if isinstance(value, float) and not math.isfinite(value):
            found[path] = repr(value)
            return None
        return value

    out = clean(data, "")
    if found:
        out["notes"] = {"why_null": NON_FINITE_NOTE, "non_finite": found}
    return json.dumps(out, indent=indent, allow_nan=False, default=float) + "\n"


def git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


# rough CPU s per episode (scheduling only: the costliest jobs start first; mpc_check --cost for the MPCs)
JOB_COST = {"adaptive-dive": 0.1, "ppo": 0.05, "ppo-rl": 0.05, "ppo-rl-realistic": 0.05, "mpc": 0.3, "mpc-oracle": 0.3, ("mpc", "realistic"): 3.5,
            ("mpc-oracle", "realistic"): 3.5}
DEFAULT_OUT = "results/compare"
MAX_FIN_FREQUENCY = 20.0  # Hz; the thesis runs 6 and 8 Hz: a CLI sanity bound, not a model limit
FULL = {"draws": 47, "held_out_per_condition": 10, "realistic_episodes": 100}  # >= 100 episodes per (policy, plane, track)
QUICK = {"draws": 1, "held_out_per_condition": 1, "realistic_episodes": 2, "episode_duration": 4.0, "bootstrap": 200}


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
    parser.add_argument("--track", choices=TRACKS + ("all",), default="all")
    parser.add_argument("--quick", action="store_true",
                        help=f"a tiny run for tests: {QUICK} (explicit flags still win)")
    parser.add_argument("--draws", type=cli.number(0, integer=True), default=None,
                        help=f"nominal: random cases per env and frequency, >= 0 (default {FULL['draws']})")
    parser.add_argument("--fin-frequencies", type=cli.number(0, MAX_FIN_FREQUENCY, low_open=True), nargs="+",
                        default=[6.0, 8.0], help=f"nominal: Hz, each in (0, {MAX_FIN_FREQUENCY:g}]")
    parser.add_argument("--held-out-per-condition", type=cli.number(1, integer=True), default=None,
                        help=f"held-out: episodes per condition (default {FULL['held_out_per_condition']})")
    parser.add_argument("--realistic-episodes", type=cli.number(1, integer=True), default=None,
                        help=f"realistic: episodes per plane (default {FULL['realistic_episodes']})")
    parser.add_argument("--seed", type=cli.number(0, 2**31 - 1, integer=True), default=tracks.NOMINAL_SEED,
                        help="nominal track's base seed (held-out and realistic seeds are fixed in agents/tracks.py)")
    parser.add_argument("--bootstrap", type=cli.number(100, integer=True), default=None,
                        help="bootstrap resamples per CI (default 2000)")
    parser.add_argument("--workers", type=cli.number(1, integer=True), default=min(2, os.cpu_count() or 1))
    parser.add_argument("--driver", choices=("batched", "single"), default="batched",
                        help="batched: each group of cases with one env configuration as one native vector env "
                             "(default); single: one gym.make env, episode after episode (the same numbers, slower)")
    parser.add_argument("--policies", type=_policy_name, nargs="+", default=None,
                        help="policy labels or controller names (default: all)")
    parser.add_argument("--models", default="agents/models", help="folder of the multi-seed agents (dive/, yaw/, dive-rl/, yaw-rl/, yaw-rl-realistic/)")
    parser.add_argument("--episode-duration", type=cli.number(0, low_open=True), default=None,
                        help="seconds, > 0 (default: the env's 60 s)")
    parser.add_argument("--fin-ripple-scale", type=cli.number(0, MAX_FIN_RIPPLE_SCALE), default=1.0,
                        help=f"the fin load's harmonics times this, in [0, {MAX_FIN_RIPPLE_SCALE:g}] (the env keyword fin_ripple_scale; "
                             "default 1: as printed in the thesis)")
    parser.add_argument("--write-docs", action="store_true",
                        help=f"also write {DOCS_PATH} and {SUMMARY_PATH}'s section (between its markers) from this run")
    args = parser.parse_args(argv)
    preset = QUICK if args.quick else {}
    for key, full in (*FULL.items(), ("episode_duration", None), ("bootstrap", 2000)):
        if getattr(args, key) is None:
            setattr(args, key, preset.get(key, full))
    cli.check_out_folder(parser, args.out, args.force, default=DEFAULT_OUT)
    _check_env_settings(parser, args)
    return args


def _check_env_settings(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Build each nominal env configuration once here, so that a setting the env refuses fails before any episode."""
    import gymnasium as gym

    import bauv_gym  # noqa: F401

    kwargs = env_kwargs_of(args)
    for env_id in ENV_IDS:
        for f in args.fin_frequencies:
            try:
                gym.make(env_id, fin_frequency=f, **kwargs).close()
            except ValueError as err:
                parser.error(f"{env_id} with --fin-frequencies {f:g}"
                             + ("" if args.episode_duration is None else f" --episode-duration {args.episode_duration:g}")
                             + f": {err}")


def env_kwargs_of(args: argparse.Namespace) -> dict[str, float]:
    """The env keywords every case of this run adds to its track's; the defaults add none (so their cases stay as they are)."""
    kwargs = {} if args.episode_duration is None else {"episode_duration": args.episode_duration}
    if args.fin_ripple_scale != 1.0:
        kwargs["fin_ripple_scale"] = args.fin_ripple_scale
    return kwargs


def build_cases(args: argparse.Namespace) -> list[tracks.Case]:
    env_kwargs = env_kwargs_of(args)
    chosen = TRACKS if args.track == "all" else (args.track,)
    cases: list[tracks.Case] = []
    if "nominal" in chosen:
        cases += tracks.nominal_cases(args.draws, tuple(args.fin_frequencies), args.seed, env_kwargs)
    if "held-out" in chosen:
        cases += tracks.held_out_cases(args.held_out_per_condition, env_kwargs)
    if "realistic" in chosen:
        cases += tracks.realistic_cases(args.realistic_episodes, env_kwargs)
    tracks.check_seeds(cases, args.models, args.seed, max(args.draws, 1000))
    return cases


def run_jobs(jobs: list, workers: int) -> list[dict]:
    """Every job's rows; the largest jobs first, so the two workers finish together."""
    from tqdm import tqdm

    def cost(job) -> float:
        spec, cases = job[0], job[1]
        return len(cases) * JOB_COST.get((spec.controller, cases[0].track), JOB_COST.get(spec.controller, 0.03))

    jobs = sorted(jobs, key=cost, reverse=True)
    episodes = sum(len(j[1]) for j in jobs)
    rows: list[dict] = []
    with tqdm(total=episodes, desc="episodes") as bar:
        if workers == 1:
            results = map(run_job, jobs)
        else:
            ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
            pool = ctx.Pool(workers)
            results = pool.imap_unordered(run_job, jobs)
        try:
            for result in results:
                rows.extend(result)
                bar.update(len(result))
        except BaseException:  # Ctrl-C or a failed job: close() would let the queued jobs run on in the workers
            if workers > 1:
                pool.terminate()
            raise
        finally:
            if workers > 1:
                pool.close()
                pool.join()
    return rows


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    named = args.policies
    specs = [p for p in POLICIES if (p.default if named is None else (p.label in named or p.controller in named))]
    cases = build_cases(args)
    jobs = [(k, group[: dict(s.subset).get(group[0].track)], args.models, args.driver) for group in group_cases(cases)
            for s in specs if group[0].env_id in s.env_ids for k in per_seed(s, group[0].env_id, args.models)]
    start, load_start = time.perf_counter(), os.getloadavg()[0]
    rows = run_jobs(jobs, args.workers)
    wall = time.perf_counter() - start
    load_average = {"start": load_start, "end": os.getloadavg()[0], "cores": os.cpu_count()}  # what the wall clocks ran beside
    if not any("unavailable" not in r for r in rows):
        why = sorted({f"{r['policy']} on {r['env_id']}: {r['unavailable']}" for r in rows})
        print("benchmarks.compare: no episode ran, nothing written (" + "; ".join(why) + ")", file=sys.stderr)
        return 1
    rows.sort(key=lambda r: (TRACKS.index(r["track"]), r["env_id"], r["fin_frequency"], r["case"], r["seed"],
                             POLICY_ORDER.index(r["policy"])))
    aggs, rankings = aggregate(rows, POLICY_ORDER, n_resamples=args.bootstrap)
    seed_aggs = seed_aggregate(rows, POLICY_ORDER, n_resamples=args.bootstrap)
    command = "python -m benchmarks.compare " + " ".join(argv if argv is not None else sys.argv[1:])
    settings = {"git_commit": git_commit(), "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
                "command": command.strip(), "track": args.track, "quick": args.quick, "draws": args.draws,
                "fin_frequencies": args.fin_frequencies, "held_out_per_condition": args.held_out_per_condition,
                "realistic_episodes": args.realistic_episodes, "seed": args.seed, "episode_duration": args.episode_duration,
                "env_kwargs": env_kwargs_of(args), "fin_ripple_scale": args.fin_ripple_scale,
                "bootstrap_resamples": args.bootstrap, "models": args.models, "workers": args.workers, "driver": args.driver,
                "load_average": load_average,
                "seeds": {t: sorted({c.seed for c in cases if c.track == t}) for t in TRACKS},
                "policies": [dataclasses.asdict(s) for s in specs], "wall_time_s": wall, "episodes": len(rows),
                "subsets": [f"{s.label} on the {track} track: the first {k} cases of each plane and fin frequency"
                            for s in specs for track, k in s.subset if track in {c.track for c in cases}]}
    text = markdown(aggs, rankings, rows, settings, seed_aggs)
    with atomic.atomic_folder(args.out) as work:  # tables and figures of one run, swapped in together
        with open(os.path.join(work, "compare.md"), "w") as fh:
            fh.write(text)
        episodes = [{k: v for k, v in r.items() if k != "trajectory"} for r in rows]
        with open(os.path.join(work, "compare.json"), "w") as fh:
            fh.write(strict_json_text({"settings": settings, "aggregates": aggs, "rankings": rankings,
                                       "seed_aggregates": seed_aggs, "episodes": episodes}, indent=1))
        fieldnames = sorted({k for r in episodes for k in r})
        with open(os.path.join(work, "compare.csv"), "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=fieldnames)
            writer.writeheader()
            writer.writerows(episodes)
        plots(rows, work)
    if args.write_docs:
        atomic.write_text(DOCS_PATH, text)
        for name in sorted(os.listdir(args.out)):
            if name.endswith(".png"):
                with open(os.path.join(args.out, name), "rb") as src, atomic.atomic_path(os.path.join(FIGURES_DIR, name)) as tmp:
                    with open(tmp, "wb") as dst:
                        dst.write(src.read())
        write_summary_section(SUMMARY_PATH, summary_section(aggs, rankings, settings, seed_aggs))
    print(text)
    print(f"{len(rows)} episodes in {wall:.0f} s -> {args.out}/")
    return 0


if __name__ == "__main__":
    cli.run_main(main, "benchmarks.compare")
