"""The MPC section's tables (docs/controllers.md, "MPC") and the MPC rows' cost on the benchmark tracks.

    python -m benchmarks.studies.mpc_check                         # tables: thesis env, realistic preset, +-5 N dive load
    python -m benchmarks.studies.mpc_check --cost --per-group 2    # CPU per episode on a sample of every track group
    python -m benchmarks.studies.mpc_check --cost --per-group 20 --tracks nominal
    python -m benchmarks.studies.mpc_check --cost --tracks realistic --design '{"rate_weight": 2}'
    python -m benchmarks.studies.mpc_check --cost --per-group 3 --tracks validation --design '{"rate_weight": 8}'

Tables: servo k=2, "mpc", "mpc-oracle" (an upper bound: the true plant and, with the realism layer,
the true disturbance) and "mpc" with effort_scale=0.01 on the same five cases per plane: fin scales
0.75 / 1.0 / 1.25 at the fixed set point of `benchmarks.compare` (2 m, 25 deg; seed 0) and the
random draws of seeds 1 and 2; 60 s episodes at 8 Hz, steady = last 20 s, through the batched
evaluator (`run_episodes`, one vector env per policy and setting). The dive load rows add a constant
heave force D_0 = +-5 N (the realistic preset's range). Per row: mean return (and per episode),
steady RMS error, max |beta|, failures, the share of steps on which OSQP ran (the others: the
unconstrained optimum was feasible), the per-step QP time (CPU median / p99 over every step of every
episode) and the controller's CPU time per episode (its `act` and `reset`, not the env).

--cost takes the first --per-group cases of every (track, env, fin frequency, env kwargs; held-out:
condition) group of the full benchmark (`agents.tracks`, as `benchmarks.compare` runs them), runs "mpc" and
"mpc-oracle" on them batched (with --design's arguments) and prints, per (track, plane, policy),
the measured CPU per episode (controller, and controller + env), the QP statistics, failures, mean
return and the CPU times the track's episode count. Batches of
--per-group episodes: the full run's batches of 20-100 share the per-step overhead further.
"""

from __future__ import annotations

import os

# one BLAS thread: on a loaded 2-core machine OpenBLAS's worker threads spin and multiply the CPU
# time of the small dense solves (the oracle's per-episode design among them, many times its
# single-threaded cost); set before numpy is imported, and an explicit setting wins
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import bauv_gym  # noqa: F401, E402  (registration)
from bauv_gym.evaluation import episode_metrics, run_episodes  # noqa: E402
from agents import atomic, cli, tracks  # noqa: E402

TABLE_CASES = [({"target": None, "fin_scale": s}, 0) for s in tracks.FIXED_SCALES] + [(None, 1), (None, 2)]
POLICIES = [("servo k=2", "servo", {"k": 2}), ("mpc", "mpc", {}), ("mpc-oracle (upper bound)", "mpc-oracle", {}),
            ("mpc, effort_scale=0.01", "mpc", {"effort_scale": 0.01})]
SETTINGS = [  # (label, env ids, env kwargs, policy labels)
    ("thesis env", tracks.ENV_IDS, {}, None),
    ("realistic preset", tracks.ENV_IDS, {"realism": "realistic"}, None),
    ("dive, D_0 = +5 N", ("BAUVDive-v0",), {"disturbance": {"force": 5.0}}, ("servo k=2", "mpc", "mpc-oracle (upper bound)")),
    ("dive, D_0 = -5 N", ("BAUVDive-v0",), {"disturbance": {"force": -5.0}}, ("servo k=2", "mpc", "mpc-oracle (upper bound)")),
]
COST_POLICIES = [("mpc", "mpc", {}), ("mpc-oracle", "mpc-oracle", {})]


class TimedBatch:
    """A policy's batch with the CPU time of its `reset` and `act` summed (the controller's share of a run)."""

    def __init__(self, batch):
        self.inner, self.cpu = batch, 0.0

    def reset(self, env=None):
        started = time.process_time()
        self.inner.reset(env)
        self.cpu += time.process_time() - started

    def act(self, observations):
        started = time.process_time()
        out = self.inner.act(observations)
        self.cpu += time.process_time() - started
        return out


def run_group(env_id: str, env_kwargs: dict, name: str, design: dict, seeds: list[int], options: list[dict | None],
              duration: float, fin_frequency: float = 8.0) -> dict:
    """One policy on one batch of episodes: metrics per episode, QP statistics, CPU (controller, total)."""
    from baselines import make_controller

    kwargs = dict(observation="state", fin_frequency=fin_frequency, episode_duration=duration, **env_kwargs)
    env = gym.make(env_id, **kwargs)
    started = time.process_time()
    controller = make_controller(name, env, **design)
    design_cpu = time.process_time() - started
    vector_env = gym.make_vec(env_id, num_envs=len(seeds), **kwargs)
    batch = TimedBatch(controller.batch(len(seeds)))
    started = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the edge set points' "reference asks for ..." notes
        trajectories = run_episodes(vector_env, batch, seeds, options)
    total = time.process_time() - started
    base = env.unwrapped
    metrics = [episode_metrics(t, base.spec_plane.name, base.control_period, duration) for t in trajectories]
    stats = batch.inner.solve_time_stats() if hasattr(batch.inner, "solve_time_stats") else []
    vector_env.close()
    return {"metrics": metrics, "max_abs_beta": [float(np.max(np.abs(t.beta))) for t in trajectories], "stats": stats,
            "controller_cpu": batch.cpu, "design_cpu": design_cpu, "total_cpu": total, "episodes": len(seeds)}


def _solve_summary(stats: list[dict]) -> tuple[float, float, float]:
    """(OSQP share of all steps, CPU median, CPU p99 of the per-step QP time in ms; medians / p99 of the episodes)."""
    if not stats:
        return math.nan, math.nan, math.nan
    steps = sum(s["steps"] for s in stats)
    calls = sum(s["osqp_calls"] for s in stats)
    return calls / steps, float(np.median([s["cpu_median"] for s in stats]) * 1e3), float(max(s["cpu_p99"] for s in stats) * 1e3)


def tables(duration: float) -> str:
    lines = []
    for label, env_ids, env_kwargs, policies in SETTINGS:
        lines += [f"\n{label} ({', '.join(f'{k}={v}' for k, v in env_kwargs.items()) or 'defaults'}), {duration:g} s episodes",
                  "| env | policy | return, mean (per episode) | steady RMS error, mean | max abs beta | failed | OSQP steps "
                  "| QP time CPU median / p99 | controller CPU per episode |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for env_id in env_ids:
            target = tracks.FIXED_TARGETS[env_id]
            seeds = [seed for _, seed in TABLE_CASES]
            options = [None if o is None else dict(o, target=target) for o, _ in TABLE_CASES]
            unit, scale = ("m", 1.0) if env_id == "BAUVDive-v0" else ("deg", math.degrees(1.0))
            for policy_label, name, design in POLICIES:
                if policies is not None and policy_label not in policies:
                    continue
                result = run_group(env_id, env_kwargs, name, design, seeds, options, duration)
                m = result["metrics"]
                returns = [row["return"] for row in m]
                steady = np.array([row["rms_error_steady"] for row in m]) * scale
                finite = steady[np.isfinite(steady)]
                share, median, p99 = _solve_summary(result["stats"])
                qp = "-" if math.isnan(share) else f"{share * 100:.1f} %"
                qp_time = "-" if math.isnan(share) else f"{median:.3f} / {p99:.2f} ms"
                rms = f"{np.mean(finite):.3g} {unit}" + ("" if finite.size == len(m) else f" (of {finite.size})") if finite.size else "-"
                lines.append(f"| {env_id.split('-')[0][4:].lower()} | {policy_label} | {np.mean(returns):.4g} "
                             f"({', '.join(f'{r:.4g}' for r in returns)}) | {rms} | {math.degrees(max(result['max_abs_beta'])):.0f} deg "
                             f"| {sum(row['failed'] for row in m):.0f} / {len(m)} | {qp} | {qp_time} "
                             f"| {result['controller_cpu'] / len(m):.2f} s |")
                print(lines[-1], flush=True)
    return "\n".join(lines)


COST_TRACKS = (*tracks.TRACKS, "validation")  # validation: the realistic preset on the tuning split's seeds


def validation_cases(episodes: int) -> list[tracks.Case]:
    """The realistic preset on `agents.splits`' validation seeds (disjoint from every track): episode i
    at seed VALIDATION_SEED + i, 6 Hz (i even) or 8 Hz (i odd), as the classical tuning scores designs."""
    from agents import splits

    extra = (("realism", "realistic"),)
    return [tracks.Case("validation", env_id, splits.FIN_FREQUENCIES[i % len(splits.FIN_FREQUENCIES)], f"draw {i}",
                        splits.VALIDATION_SEED + i, (), extra) for env_id in tracks.ENV_IDS for i in range(episodes)]


def cost(per_group: int, track_names: tuple[str, ...] = tracks.TRACKS, design: dict | None = None) -> str:
    full = tracks.nominal_cases(47, (6.0, 8.0)) + tracks.held_out_cases(10) + tracks.realistic_cases(100)
    full += validation_cases(100) if "validation" in track_names else []
    groups: dict[tuple, list[tracks.Case]] = {}
    for case in (c for c in full if c.track in track_names):  # held-out: per condition too (several share one env group and differ in cost)
        condition = case.name if case.track == "held-out" else ""
        groups.setdefault((case.track, case.env_id, case.fin_frequency, case.env_kwargs, condition), []).append(case)
    totals: dict[tuple, dict] = {}
    for (track, env_id, f, env_kwargs, condition), cases in groups.items():
        sample = cases[:per_group]
        for label, name, defaults in COST_POLICIES:
            result = run_group(env_id, dict(env_kwargs), name, {**defaults, **(design or {})}, [c.seed for c in sample],
                               [c.reset_options() for c in sample], 60.0, fin_frequency=f)
            row = totals.setdefault((track, env_id, label), {"episodes": 0, "controller": 0.0, "total": 0.0, "full": 0.0,
                                                             "full_episodes": 0, "stats": [], "failed": 0, "returns": []})
            per_episode = result["controller_cpu"] / len(sample)
            row["episodes"] += len(sample)
            row["controller"] += result["controller_cpu"]
            row["total"] += result["total_cpu"]
            row["full"] += per_episode * len(cases)  # this group's measured cost per episode, times its size
            row["full_episodes"] += len(cases)
            row["stats"] += result["stats"]
            row["failed"] += sum(m["failed"] for m in result["metrics"])
            row["returns"] += [m["return"] for m in result["metrics"]]
            print(f"  {track} {env_id} {f:g} Hz {dict(env_kwargs) or ''} {condition} {label}: {per_episode:.2f} s controller CPU per episode "
                  f"({len(sample)} episodes)", flush=True)
    lines = ["| track | plane | policy | sampled episodes | controller CPU per episode | controller + env CPU per episode "
             "| OSQP steps | QP time CPU median / p99 | failed | return, mean | full track: episodes, controller CPU |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (track, env_id, label), row in totals.items():
        share, median, p99 = _solve_summary(row["stats"])
        lines.append(f"| {track} | {tracks.PLANE[env_id]} | {label} | {row['episodes']} | {row['controller'] / row['episodes']:.2f} s "
                     f"| {row['total'] / row['episodes']:.2f} s | {share * 100:.1f} % | {median:.3f} / {p99:.2f} ms "
                     f"| {row['failed']:.0f} / {row['episodes']} | {np.mean(row['returns']):.4g} "
                     f"| {row['full_episodes']}, {row['full']:.0f} s |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cost", action="store_true", help="CPU per episode of mpc and mpc-oracle on every track (a sample)")
    parser.add_argument("--per-group", type=cli.number(1, 100, integer=True), default=2,
                        help="--cost: episodes taken from each (track, env, fin frequency, env kwargs) group, 1-100")
    parser.add_argument("--tracks", default=",".join(tracks.TRACKS),
                        help=f"--cost: comma-separated subset of {COST_TRACKS} (validation: the realistic preset on "
                             "agents.splits' validation seeds, for choosing design arguments off the tracks)")
    parser.add_argument("--design", default="{}",
                        help="--cost: design arguments for both policies, a JSON object (e.g. '{\"rate_weight\": 2}')")
    parser.add_argument("--duration", type=cli.number(1.0, 600.0), default=60.0,
                        help="tables: episode length in s, in [1, 600] (shorter only for a quick look; steady = last 20 s)")
    parser.add_argument("--out", default=None, help="also write the printed report and settings here (JSON)")
    args = parser.parse_args(argv)
    chosen = tuple(t.strip() for t in args.tracks.split(",") if t.strip())
    if not chosen or set(chosen) - set(COST_TRACKS):
        parser.error(f"--tracks {args.tracks!r} is not valid; give a comma-separated subset of {COST_TRACKS}")
    try:
        design = json.loads(args.design)
    except json.JSONDecodeError as err:
        parser.error(f"--design {args.design!r} is not valid JSON: {err}")
    if not isinstance(design, dict):
        parser.error(f"--design {args.design!r} is not valid; give a JSON object of design arguments")
    started = time.perf_counter()
    report = cost(args.per_group, chosen, design) if args.cost else tables(args.duration)
    wall = time.perf_counter() - started
    print(report)
    print(f"\n{wall:.0f} s wall")
    if args.out:
        atomic.write_json(args.out, {"command": "python -m benchmarks.studies.mpc_check " + " ".join(sys.argv[1:] if argv is None else argv),
                                     "wall_s": wall, "report": report})
    return 0


if __name__ == "__main__":
    sys.exit(main())
