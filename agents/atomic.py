"""Atomic writes: a temporary file (or folder) beside the target, then os.replace.

A crash or an error half-way leaves the previous file or folder (or none), never a half-written
one. Files and folders get the mode a plain `open()` / `os.mkdir()` would give (the umask's), not
the 0600 / 0700 of mkstemp / mkdtemp.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from typing import Any


def _umask() -> int:
    mask = os.umask(0)  # the only portable way to read it; set straight back
    os.umask(mask)
    return mask


def _plain_mode(directory: bool) -> int:
    return (0o777 if directory else 0o666) & ~_umask()


@contextlib.contextmanager
def atomic_path(path: str) -> Iterator[str]:
    """Yield a temporary path with `path`'s extension; on success it replaces `path`."""
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=directory)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, _plain_mode(directory=False))  # after the writer: some recreate the file
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def new_folder_beside(path: str) -> str:
    """An empty temporary folder in `path`'s parent (created if missing), to be swapped in later."""
    target = os.path.abspath(path)
    parent = os.path.dirname(target)
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=f".{os.path.basename(target)}.tmp-", dir=parent)
    os.chmod(tmp, _plain_mode(directory=True))
    return tmp


def swap_in_folder(tmp: str, path: str) -> None:
    """Put the finished folder `tmp` at `path`; a previous `path` is removed only once `tmp` is in place.

    Two renames (POSIX has no portable atomic exchange of folders): a crash between them leaves the
    previous run, complete, under `.<name>.old-*` beside `path`, never a mix of two runs.
    """
    target = os.path.abspath(path)
    old = None
    if os.path.lexists(target):
        old = tempfile.mkdtemp(prefix=f".{os.path.basename(target)}.old-", dir=os.path.dirname(target))
        os.rmdir(old)
        os.rename(target, old)
    os.rename(tmp, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


class Discard(Exception):
    """Raise inside `atomic_folder` to drop the new folder quietly and keep `path` as it was."""


@contextlib.contextmanager
def atomic_folder(path: str) -> Iterator[str]:
    """Yield a fresh folder beside `path`; on success it replaces `path` as a whole. On an exception
    (Ctrl-C included) it is removed and `path` is untouched; `Discard` is not re-raised."""
    tmp = new_folder_beside(path)
    try:
        yield tmp
        swap_in_folder(tmp, path)
    except Discard:
        pass
    finally:
        if os.path.exists(tmp):
            shutil.rmtree(tmp, ignore_errors=True)


def write_text(path: str, text: str) -> None:
    with atomic_path(path) as tmp, open(tmp, "w") as fh:
        fh.write(text)


def write_json(path: str, data: Any, **json_kwargs: Any) -> None:
    write_text(path, json.dumps(data, **{"indent": 2, **json_kwargs}) + "\n")


def save_figure(fig, path: str, **savefig_kwargs: Any) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **savefig_kwargs)
