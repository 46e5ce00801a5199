"""Mutation testing (mutmut 3) in a scratch copy of the tree, never in the checkout.

    python tests/mutation.py                                   # the [tool.mutmut] set in pyproject.toml
    python tests/mutation.py --module bauv_gym/evaluation.py --tests tests/test_evaluation.py

mutmut 3 writes its mutants into ``mutants/`` under the directory it runs in; this script copies the
files git knows about (tracked, and untracked but not ignored) into ``--dir``, narrows that copy's
``[tool.mutmut]`` to ``--module`` / ``--tests`` when given, runs ``nice -n 10 mutmut run
--max-children 1`` there with the numba JIT off (numba cannot compile mutmut's trampolines), and
prints the score per module. docs/testing.md records what was run and what survived.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
KILLED = ("killed", "timeout")  # mutmut's own score counts a timeout as a kill
NOT_RUN = ("skipped", "not checked")  # "no tests" (no selected test reaches the mutant) counts as a survivor


@dataclass
class Args:
    module: list[str] = field(default_factory=list)
    tests: list[str] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    dir: Path = REPO / "build" / "mutation"
    max_children: int = 1
    json_out: Path | None = None


def parse_args(argv: list[str] | None = None) -> Args:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--module", action="append", default=[], help="source file to mutate (repeatable); default: pyproject's set")
    parser.add_argument("--tests", action="append", default=[], help="pytest selection for this run (repeatable); default: pyproject's")
    parser.add_argument("names", nargs="*", help="mutant name globs for `mutmut run`, e.g. 'bauv_gym.envs.x_step_reward*'")
    parser.add_argument("--dir", type=Path, default=Args.dir, help="scratch copy of the tree (default build/mutation)")
    parser.add_argument("--max-children", type=int, default=Args.max_children, help="parallel mutant workers (default 1)")
    parser.add_argument("--json-out", type=Path, default=None, help="also write the per-module counts here")
    return Args(**vars(parser.parse_args(argv)))


def tree_label() -> str:
    """HEAD and, if the checkout differs from it, the changed paths (the copy takes the working tree as it is)."""
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    changed = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=REPO,
                             capture_output=True, text=True).stdout.split("\n")
    changed = [line[3:] for line in changed if line.strip()]
    return head + (f" + uncommitted {', '.join(changed)}" if changed else "")


def copy_tree(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                           cwd=REPO, check=True, capture_output=True).stdout.decode().split("\0")
    if dest.exists():
        shutil.rmtree(dest)
    for name in filter(None, files):
        source = REPO / name
        if source.is_file():  # a tracked file someone deleted is skipped
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest / name)


def narrow_config(pyproject: Path, modules: list[str], tests: list[str]) -> None:
    """Rewrite only_mutate / the test selection of the copy's [tool.mutmut] table."""
    text = pyproject.read_text()
    for key, values in (("only_mutate", modules), ("pytest_add_cli_args_test_selection", tests)):
        if not values:
            continue
        text = re.sub(rf"(?m)^{key} = .*\n", "", text)
        text = text.replace("[tool.mutmut]\n", f"[tool.mutmut]\n{key} = {json.dumps(values)}\n", 1)
    pyproject.write_text(text)


def module_of(mutant: str) -> str:
    # mutmut names a mutant `package.module.x_function__mutmut_N` (methods: `xǁClassǁmethod__mutmut_N`)
    parts = mutant.split(".")
    while parts and not (parts[-1].startswith("x_") or parts[-1].startswith("xǁ")):
        parts.pop()
    return "/".join(parts[:-1]) + ".py" if parts else mutant


def score(results: str) -> dict[str, Counter]:
    by_module: dict[str, Counter] = defaultdict(Counter)
    for line in results.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            by_module[module_of(name)][status.strip()] += 1
    return dict(by_module)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    label = tree_label()
    copy_tree(args.dir)
    narrow_config(args.dir / "pyproject.toml", args.module, args.tests)
    env = dict(os.environ, BAUV_GYM_DISABLE_JIT="1")
    mutmut = [sys.executable, "-m", "mutmut"]
    subprocess.run(["nice", "-n", "10", *mutmut, "run", "--max-children", str(args.max_children), *args.names], cwd=args.dir, env=env)
    results = subprocess.run([*mutmut, "results", "--all", "true"], cwd=args.dir, env=env,
                             capture_output=True, text=True).stdout
    (args.dir / "mutmut-results.txt").write_text(results)
    counts = score(results)
    print(f"\ntree: {label}")
    print(f"{'module':40s} {'killed':>7s} {'survived':>9s} {'no tests':>9s} {'other':>6s} {'score':>7s}")
    for module, c in sorted(counts.items()):
        killed = sum(c[s] for s in KILLED)
        tested = sum(n for s, n in c.items() if s not in NOT_RUN)
        if tested == 0:
            continue
        other = tested - killed - c["survived"] - c["no tests"]  # suspicious, segfault, ...
        print(f"{module:40s} {killed:7d} {c['survived']:9d} {c['no tests']:9d} {other:6d} {100 * killed / tested:6.1f} %")
    print(f"survivors: `grep survived {args.dir / 'mutmut-results.txt'}`; a diff: `cd {args.dir} && mutmut show NAME`")
    if args.json_out:
        args.json_out.write_text(json.dumps({m: dict(c) for m, c in counts.items()}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
