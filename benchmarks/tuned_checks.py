"""Two checks behind docs/controllers.md's issue-15 section (each prints one line per design).

    python -m benchmarks.tuned_checks anti-windup   # k = 0 / 2 dive from a +-0.5 m start depth, with and without anti-windup
    python -m benchmarks.tuned_checks preview       # the realistic-tuned rows on the benchmark's realistic track

anti-windup: 20 episodes at 8 Hz, start depth +0.5 m (even i) / -0.5 m (odd i), the held-out
track's start-offset condition, on validation-split seeds `VALIDATION_SEED + 100 + i` (unused by
the tuning's 48). preview: the realistic track's cases (benchmarks/tracks.py, seeds REALISTIC_SEED
+ i, fin 6 / 8 Hz alternating); run once after the tuning, nothing is selected on it, and the
benchmark's own rows (benchmarks.compare, once the tuned rows are wired in) are the authority.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings

import gymnasium as gym
import numpy as np

from baselines import controller_class, make_controller
from bauv_gym.evaluation import episode_metrics, run_episodes

from . import splits, tracks

AW_EPISODES = 20
START_DEPTH = 0.5  # m
AW_DESIGNS = ({"k": 2}, {"k": 2, "anti_windup": True}, {"k": 0}, {"k": 0, "anti_windup": True})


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
            maker = lambda env, r=row, c=controller: make_controller(c, env, **tuned_design(r, plane, "realistic"))  # noqa: E731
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
    args = parser.parse_args(argv)
    splits.check_disjoint()
    anti_windup() if args.check == "anti-windup" else preview()
    return 0


if __name__ == "__main__":
    sys.exit(main())
