"""Two checks behind docs/controllers.md's anti-windup, tuning and margins section (each prints one line per design).

    python -m benchmarks.studies.tuned_checks anti-windup   # k = 0 / 2 dive from a +-0.5 m start depth, with and without anti-windup
    python -m benchmarks.studies.tuned_checks anti-windup --write-docs   # its table, into docs/controllers.md between its markers
    python -m benchmarks.studies.tuned_checks preview       # the realistic-tuned rows on the benchmark's realistic track

anti-windup: 20 episodes at 8 Hz, start depth +0.5 m (even i) / -0.5 m (odd i), the held-out
track's start-offset condition, on validation-split seeds `VALIDATION_SEED + 100 + i` (unused by
the tuning's 48); and k = 2 on a 2 m step with the fin limited to 20 deg (seed 1, fin scale 1: the
case tests/test_anti_windup.py checks), each with and without anti-windup. --write-docs writes the
table of all three, below the command, commit, date, wall time and load. preview: the realistic track's cases (agents/tracks.py, seeds REALISTIC_SEED
+ i, fin 6 / 8 Hz alternating); run once after the tuning, nothing is selected on it, and the
benchmark's own rows (benchmarks.compare, once the tuned rows are wired in) are the authority.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
import warnings

import gymnasium as gym
import numpy as np

from baselines import controller_class, make_controller
from bauv_gym.evaluation import episode_metrics, run_episode, run_episodes

from agents import splits, tracks

from benchmarks import docs_section

AW_EPISODES = 20
START_DEPTH = 0.5  # m
AW_DESIGNS = ({"k": 2}, {"k": 2, "anti_windup": True}, {"k": 0}, {"k": 0, "anti_windup": True})
STEP_TARGET, STEP_LIMIT_DEG = 2.0, 20.0  # m, deg: the limited-fin step case
DOCS_PATH = "docs/results/anti_windup.md"  # --write-docs: the table, between the markers below
AW_BEGIN = "<!-- anti-windup:begin (written by python -m benchmarks.studies.tuned_checks anti-windup --write-docs) -->"
AW_END = "<!-- anti-windup:end -->"
AW_HEADER = ("| case | without | with `anti_windup=True` |", "|---|---|---|")
AW_ROWS = (f"k = 2, {STEP_TARGET:g} m step, fin limited to {STEP_LIMIT_DEG:g} deg (seed 1)",
           f"k = 2, +-{START_DEPTH:g} m start depth (the held-out condition), {{n}} episodes",
           "k = 0, the same {n} episodes")  # {n}: the episodes run


def anti_windup(episodes: int = AW_EPISODES, episode_duration: float | None = None) -> dict[str, splits.Score]:
    """Each of AW_DESIGNS from the +-0.5 m start depth on `episodes` validation seeds (8 Hz)."""
    seeds = splits.split_seeds(splits.VALIDATION_SEED, 100, episodes)
    options = [{"initial_state": (0.0, 0.0, START_DEPTH if i % 2 == 0 else -START_DEPTH, 0.0)} for i in range(episodes)]
    kwargs = {} if episode_duration is None else {"episode_duration": episode_duration}
    env = gym.make("BAUVDive-v0", observation="state", fin_frequency=8.0, **kwargs)
    base = env.unwrapped
    scores = {}
    for design in AW_DESIGNS:
        vector = gym.make_vec("BAUVDive-v0", num_envs=episodes, observation="state", fin_frequency=8.0, **kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            trajectories = run_episodes(vector, make_controller("servo", env, **design), seeds, options)
        rows = [episode_metrics(t, "dive", base.control_period, base.episode_duration) for t in trajectories]
        s = scores[f"servo {design}"] = splits.score(rows)
        print(f"servo {design}: failed {s.failed * s.episodes:.0f}/{s.episodes}, reached {s.reached * s.episodes:.0f}/{s.episodes}, "
              f"mean return {s.mean_return:.4g}")
    return scores


def limited_step(episode_duration: float | None = None) -> list[dict]:
    """k = 2 on a STEP_TARGET step with |beta| <= STEP_LIMIT_DEG, seed 1, fin scale 1: metrics without and with anti-windup."""
    kwargs = {} if episode_duration is None else {"episode_duration": episode_duration}
    env = gym.make("BAUVDive-v0", observation="state", max_bias_angle=math.radians(STEP_LIMIT_DEG), **kwargs)
    base, options = env.unwrapped, {"target": STEP_TARGET, "fin_scale": 1.0}
    rows = []
    for on in (False, True):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            trajectory = run_episode(env, make_controller("servo", env, k=2, anti_windup=on), seed=1, options=options)
        rows.append(episode_metrics(trajectory, "dive", base.control_period, base.episode_duration))
    return rows


def anti_windup_table(step: list[dict], scores: dict[str, splits.Score]) -> str:
    """The markdown table of `limited_step`'s two runs and `anti_windup`'s four scores."""
    def start_cell(s: splits.Score) -> str:
        return (f"{s.failed * s.episodes:.0f}/{s.episodes} fail, {s.reached * s.episodes:.0f}/{s.episodes} reach the "
                f"set point, mean return {s.mean_return:.4g}")

    steps = [f"overshoot {m['overshoot_pct']:.3g} %, {'leaves the envelope' if m['failed'] else 'completes'}" for m in step]
    starts = [start_cell(scores[f"servo {design}"]) for design in AW_DESIGNS]
    cells = [steps, starts[:2], starts[2:]]
    n = scores[f"servo {AW_DESIGNS[0]}"].episodes
    return "\n".join([*AW_HEADER, *(f"| {label.format(n=n)} | {a} | {b} |" for label, (a, b) in zip(AW_ROWS, cells))])


def preview(per_plane: int = 100, episode_duration: float | None = None) -> dict[tuple[str, str], splits.Score]:
    """Every realistic-tuned row of baselines/tuned.py on the realistic track's first `per_plane` cases a plane."""
    from baselines.tuned import ROW_CONTROLLER, TUNED, tuned_design

    cases = tracks.realistic_cases(per_plane)
    assert [c.fin_frequency for c in cases[:2]] == list(splits.FIN_FREQUENCIES)  # the split's frequency rule
    kwargs = {"realism": "realistic", **({} if episode_duration is None else {"episode_duration": episode_duration})}
    scores = {}
    for plane, env_id in splits.PLANES.items():
        seeds = [c.seed for c in cases if c.env_id == env_id]
        for row in [r for (r, p, t) in TUNED if p == plane and t == "realistic"]:
            controller = ROW_CONTROLLER[row]
            maker = lambda env, r=row, c=controller, p=plane: make_controller(c, env, **tuned_design(r, p, "realistic"))  # noqa: E731
            metrics = splits.evaluate(maker, env_id, seeds, tracks.REALISTIC_SEED, kwargs,
                                      controller_class(controller).observation_mode)
            s = scores[(plane, row)] = splits.score(metrics)
            steady = [m["rms_error_steady"] for m in metrics if np.isfinite(m["rms_error_steady"])]  # NaN: failed
            steady = np.median(steady) if steady else math.nan
            print(f"realistic {plane} {row} tuned (realistic): mean return {s.mean_return:.4g}, median "
                  f"{np.median([m['return'] for m in metrics]):.4g}, failed {s.failed:.2f}, reached {s.reached:.2f}, "
                  f"median steady RMS {steady:.4g}, n = {s.episodes}", flush=True)
    return scores


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("check", choices=("anti-windup", "preview"))
    parser.add_argument("--write-docs", action="store_true", help=f"anti-windup: also write its table into {DOCS_PATH}")
    args = parser.parse_args(argv)
    if args.write_docs and args.check != "anti-windup":
        parser.error("--write-docs writes the anti-windup table only; preview prints its rows")
    splits.check_disjoint()
    if args.check == "preview":
        preview()
        return 0
    command = shlex.join(["python", "-m", "benchmarks.studies.tuned_checks", *(sys.argv[1:] if argv is None else argv)])
    started, load_start = time.time(), os.getloadavg()[0]
    table = anti_windup_table(limited_step(), anti_windup())
    print(table)
    if args.write_docs:
        from benchmarks.reproduce import run_stamp

        stamp = f"`{command}`, {run_stamp()}, {docs_section.wall_and_load(started, load_start)}:"
        docs_section.write_section(DOCS_PATH, AW_BEGIN, AW_END, f"{stamp}\n\n{table}")
        print(f"wrote {DOCS_PATH} (between its anti-windup markers)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
