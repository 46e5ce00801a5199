"""rgb_array rendering: output, reference and bias angle so far (matplotlib, Agg)."""

from __future__ import annotations

import numpy as np


def plot_history(history, plane: str, unit: str) -> np.ndarray:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), dpi=80)
    canvas = FigureCanvasAgg(fig)  # off-screen, independent of the pyplot backend
    ax_y, ax_b = fig.subplots(2, 1, sharex=True)
    if history:
        t, y, ref, beta = np.asarray(history).T
        ax_y.plot(t, y, label="output")
        ax_y.plot(t, ref, "--", label="reference")
        ax_b.plot(t, np.degrees(beta))
    ax_y.set_ylabel(f"{'depth' if plane == 'dive' else 'yaw'} ({unit})")
    ax_y.legend(loc="best")
    ax_b.set_ylabel("bias angle (deg)")
    ax_b.set_xlabel("time (s)")
    fig.tight_layout()
    canvas.draw()
    image = np.asarray(canvas.buffer_rgba())[..., :3]
    return image.copy()
