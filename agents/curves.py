"""Training curve of a staged PPO run: every stage's evaluation returns on one axis.

    python -m agents.curves agents/records/dive-1seed

Reads `<dir>/stages/stage*.json` (each a copy of one stage's train.json, in order) and writes
`<dir>/curve.png`. Stages may use different learner rewards (`reward_kind`), so each stage is drawn
in its own colour and labelled with it; returns of different reward kinds are not comparable.
"""

from __future__ import annotations

import glob
import json
import os
import sys

from bauv_gym.plotting_style import policy_styles

from . import atomic


def save_return_curve(steps, mean_return, png: str, title: str, ylabel: str, band=None) -> None:
    """One run's return against learner steps (with a (low, high) band if given), written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
    ax.plot(steps, mean_return, marker="o")
    if band is not None:
        ax.fill_between(steps, band[0], band[1], alpha=0.3)
    ax.set_xlabel("learner steps (env steps)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    atomic.save_figure(fig, png, dpi=100)
    plt.close(fig)


def plot_stages(folder: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = sorted(glob.glob(os.path.join(folder, "stages", "stage*.json")))
    if not paths:
        raise ValueError(f"no stages/stage*.json under {folder!r}")
    fig, ax = plt.subplots(figsize=(9, 4), layout="constrained")
    styles = policy_styles(paths)  # stages can outnumber the colours: each its own colour and line style
    for i, path in enumerate(paths, start=1):
        with open(path) as fh:
            rec = json.load(fh)
        curve = rec["eval_curve"]
        kind = rec["args"].get("reward_kind", "env")
        ax.plot(curve["timesteps"], curve["mean_return"], marker=".", **styles[path].line(),
                label=f"stage {i}: reward {kind}, gamma {rec['args']['gamma']}, {rec['wall_time_s'] / 60:.0f} min")
    ax.set_yscale("symlog", linthresh=10)
    ax.set_xlabel("learner steps, cumulative (env steps)")
    ax.set_ylabel("evaluation return (learner reward, per episode)")
    ax.set_title(f"PPO on {rec['args']['env_id']}")
    ax.grid(True, alpha=0.3)
    fig.legend(loc="outside right upper", fontsize=8)
    out = os.path.join(folder, "curve.png")
    atomic.save_figure(fig, out, dpi=100)
    plt.close(fig)
    return out


if __name__ == "__main__":
    for folder in sys.argv[1:] or ["agents/records/dive-1seed", "agents/records/yaw-1seed"]:
        print(plot_stages(folder))
