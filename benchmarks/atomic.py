"""Atomic file writes: a temporary file in the target's folder, then os.replace.

A crash or an error half-way leaves the previous file (or none), never a half-written one.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from typing import Any


@contextlib.contextmanager
def atomic_path(path: str) -> Iterator[str]:
    """Yield a temporary path with `path`'s extension; on success it replaces `path`."""
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=directory)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text(path: str, text: str) -> None:
    with atomic_path(path) as tmp, open(tmp, "w") as fh:
        fh.write(text)


def write_json(path: str, data: Any, **json_kwargs: Any) -> None:
    write_text(path, json.dumps(data, **{"indent": 2, **json_kwargs}) + "\n")


def save_figure(fig, path: str, **savefig_kwargs: Any) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **savefig_kwargs)
