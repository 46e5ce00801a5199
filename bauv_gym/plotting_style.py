"""One (colour, line style, marker) per drawn name, shared by every figure of the project.

The benchmark draws more policies than a colour cycle has colours (15 against tab10's 10), so a colour alone
repeats; the i-th name gets colour i mod 10 and line style i mod 4, unique for the first 20 names (the pair repeats
only after lcm(10, 4) = 20), and marker i mod 7 for plots of points. No matplotlib import: the colours are
tab10's hex codes, so this module loads without a plotting backend.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import NamedTuple

# matplotlib's tab10, in its order
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
LINE_STYLES = ("-", "--", "-.", ":")
MARKERS = ("o", "s", "^", "D", "v", "P", "X")
REFERENCE_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.0}  # a set point: black, no policy is


class Style(NamedTuple):
    color: str
    linestyle: str
    marker: str

    def line(self) -> dict[str, str]:
        """Keyword arguments of `ax.plot` / `ax.step` for a line."""
        return {"color": self.color, "linestyle": self.linestyle}

    def point(self) -> dict[str, str]:
        """Keyword arguments of `ax.errorbar` / `ax.plot` for markers only."""
        return {"color": self.color, "marker": self.marker, "linestyle": "none"}


def style_of(index: int) -> Style:
    """The style of the `index`-th name (index >= 0)."""
    return Style(COLOURS[index % len(COLOURS)], LINE_STYLES[index % len(LINE_STYLES)], MARKERS[index % len(MARKERS)])


def policy_styles(names: Iterable[str]) -> dict[str, Style]:
    """Each distinct name of `names`, in first-seen order, with its style: pass the full list (e.g. the benchmark's
    POLICY_ORDER) so that a policy keeps its style in every figure and run, whichever subset a run draws."""
    return {name: style_of(i) for i, name in enumerate(dict.fromkeys(names))}
