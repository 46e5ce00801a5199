"""Write a command's output into a marked section of a Markdown file (README.md, docs/*.md)."""

from __future__ import annotations

import os
import re
import time

from agents import atomic


def wall_and_load(started: float, load_start: float) -> str:
    """"<wall> s wall, load average <start> at the start and <now> at the end (<n> cores)": a doc stamp's run
    conditions, from the run's `time.time()` and 1-minute load average at its start."""
    return (f"{time.time() - started:.0f} s wall, load average {load_start:.1f} at the start and "
            f"{os.getloadavg()[0]:.1f} at the end ({os.cpu_count()} cores)")


def write_section(path: str, begin: str, end: str, section: str) -> None:
    """Replace the text between the `begin` and `end` marker lines of `path` with `section`.

    Without the markers the block goes at the end of the file. Written atomically.
    """
    with open(path) as fh:
        text = fh.read()
    block = f"{begin}\n{section.rstrip()}\n{end}"
    if begin in text and end in text:
        pattern = re.escape(begin) + r".*?" + re.escape(end)
        text = re.sub(pattern, lambda _: block, text, count=1, flags=re.S)
    else:
        text = text.rstrip("\n") + f"\n\n{block}\n"
    atomic.write_text(path, text)
