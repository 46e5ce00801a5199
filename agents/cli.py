"""Argument checks shared by the command-line scripts (agents.*, benchmarks.*); here, in the lower of
the two packages, so that agents imports nothing of benchmarks.

Every check runs before any work and ends in `parser.error` (exit status 2, one line naming the
bad value and the valid range), so a typo never costs a run or an earlier result.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable

BOOLEAN_WORDS = {"true": True, "1": True, "yes": True, "false": False, "0": False, "no": False}


def boolean(text: str) -> bool:
    """argparse type: true/false, 1/0, yes/no (any case); anything else is an error, not False."""
    value = BOOLEAN_WORDS.get(str(text).strip().lower())
    if value is None:
        raise argparse.ArgumentTypeError(f"{text!r} is not a boolean; use one of {', '.join(BOOLEAN_WORDS)}")
    return value


def number(low: float = -math.inf, high: float = math.inf, *, low_open: bool = False, high_open: bool = False,
           integer: bool = False) -> Callable[[str], float]:
    """argparse type: a finite number (an integer if `integer`) within the given bounds."""
    left, right = "(" if low_open else "[", ")" if high_open else "]"
    kind = "an integer" if integer else "a finite number"
    if math.isinf(high):
        span = f"{'>' if low_open else '>='} {low:g}"
    else:
        span = f"in {left}{low:g}, {high:g}{right}"

    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {kind}; it must be {kind} {span}") from None
        inside = math.isfinite(value) and (value > low if low_open else value >= low) and (
            value < high if high_open else value <= high)
        if not inside:
            raise argparse.ArgumentTypeError(f"{text!r} is out of range; it must be {kind} {span}")
        return value

    parse.__name__ = "integer" if integer else "number"  # argparse names the type in some messages
    return parse


def _nearest_existing(path: str) -> str:
    while not os.path.lexists(path):
        path = os.path.dirname(path)
    return path


def _probe_folder(parser: argparse.ArgumentParser, flag: str, path: str, folder: str) -> None:
    """Fail unless a file can be created in `folder` (created if missing): os.access says yes to root."""
    try:
        os.makedirs(folder, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        parser.error(f"{flag} {path!r} is not writable: {err.strerror or err} ({folder!r})")


def _replaceable(path: str, default: str | None) -> bool:
    return default is not None and os.path.realpath(path) == os.path.realpath(default)


def check_out_folder(parser: argparse.ArgumentParser, path: str, force: bool, default: str | None = None,
                     flag: str = "--out", protected: str | None = None, in_place: bool = False) -> None:
    """`path` must be (or become) a writable folder; an existing non-empty one needs --force, except
    the script's own default folder (`default`), which a run replaces as a whole. Under `protected`
    (the shipped models) --force is always needed. `in_place`: the run writes into `path` itself;
    otherwise into a new folder beside it (`atomic.atomic_folder`), so the parent must be writable."""
    target = os.path.abspath(path)
    existing = _nearest_existing(target)
    if existing == target and not os.path.isdir(target):
        parser.error(f"{flag} {path!r} is a file; it must be a folder")
    if existing != target and not os.path.isdir(existing):
        parser.error(f"{flag} {path!r} lies under {existing!r}, which is a file")
    _probe_folder(parser, flag, path, target if (in_place and existing == target) else os.path.dirname(target))
    if os.path.isdir(target) and os.listdir(target) and not force:
        shipped = protected is not None and os.path.commonpath([target, os.path.realpath(protected)]) == os.path.realpath(protected)
        if shipped:
            parser.error(f"{flag} {path!r} holds a shipped model; pass --force to replace it")
        if not _replaceable(path, default):
            parser.error(f"{flag} {path!r} is not empty; pass --force to replace what it holds, or choose a new folder")


def check_out_file(parser: argparse.ArgumentParser, path: str, force: bool, default: str | None = None,
                   flag: str = "--out") -> None:
    """`path` must be a writable file path; an existing file needs --force, except the default one."""
    target = os.path.abspath(path)
    if os.path.isdir(target):
        parser.error(f"{flag} {path!r} is a folder; it must be a file path")
    existing = _nearest_existing(os.path.dirname(target))
    if not os.path.isdir(existing):
        parser.error(f"{flag} {path!r} lies under {existing!r}, which is a file")
    _probe_folder(parser, flag, path, os.path.dirname(target))
    if os.path.exists(target) and not force and not _replaceable(path, default):
        parser.error(f"{flag} {path!r} exists; pass --force to replace it")


def add_ray_arguments(parser: argparse.ArgumentParser, object_store_mb: int = 200) -> None:
    """--address, --num-cpus and --object-store-mb of a script that runs on Ray (`start_ray`)."""
    parser.add_argument("--address", default=None, help="a Ray cluster (e.g. auto, ray://host:10001); default: a local instance")
    parser.add_argument("--num-cpus", type=number(1, integer=True), default=None,
                        help="CPUs of the local instance (default: all); ignored with --address")
    parser.add_argument("--object-store-mb", type=number(80, integer=True), default=object_store_mb,
                        help="object store of the local instance, MB (trials pass only small dicts)")


def start_ray(args: argparse.Namespace, env_vars: dict[str, str] | None = None) -> None:
    """ray.init for `add_ray_arguments`' options: the cluster at --address, else a local instance of
    --num-cpus CPUs. Its workers import this checkout (PYTHONPATH) with one OpenMP thread, plus `env_vars`."""
    import ray

    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    runtime_env = {"env_vars": {"PYTHONPATH": repo, "OMP_NUM_THREADS": "1", **(env_vars or {})}}
    if args.address:
        ray.init(address=args.address, runtime_env=runtime_env)
    else:
        ray.init(num_cpus=args.num_cpus, object_store_memory=args.object_store_mb * 1024 * 1024,
                 include_dashboard=False, runtime_env=runtime_env, configure_logging=False)


INTERRUPTED = 130  # what a shell reports for a command stopped by SIGINT (128 + 2)


def run_main(main: Callable[[], int | None], name: str) -> None:
    """`raise SystemExit(main())`, and on Ctrl-C a one-line note and exit status 130 instead of a traceback.

    The scripts write their results atomically (agents.atomic: a temporary file or folder, then a rename), so an
    interrupted run leaves no partial result; a pool or a Ray cluster the script started is stopped as the exception
    unwinds through it.
    """
    import sys

    try:
        raise SystemExit(main())
    except KeyboardInterrupt:
        print(f"{name}: interrupted; no partial result written", file=sys.stderr)
        raise SystemExit(INTERRUPTED) from None

