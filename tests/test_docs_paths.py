"""No tracked Markdown file cites a path outside the repository (issue 14, sec. 3).

The thesis is cited bibliographically (author, title, chapter / section / equation), never by a
file on the development machine; scratch output (/tmp), the workspace (/work, ../shared) and home
directories do not exist in a fresh clone. Relative Markdown links must name a file of the repository.
"""

from __future__ import annotations

import os
import re
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# an absolute path into a machine's directories (not a URL: no "//" or word character before the slash)
ABSOLUTE = re.compile(r"(?<![\w:/.-])(/(?:tmp|work|home|root|Users|mnt|var|opt|srv|scratch)/|~/)")
# the workspace next to the repository (the spec, style notes) and the spec's own file name
OUTSIDE = re.compile(r"\.\./shared\b|\bshared/(?:thesis|STYLE)\.md|\bthesis\.md\b|file://")
LINK = re.compile(r"\]\(([^)\s]+)\)")


def tracked_markdown() -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "*.md"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        files = out.split()
    except (OSError, subprocess.CalledProcessError):  # not a git checkout (an sdist): every .md below the root
        files = [os.path.relpath(os.path.join(d, f), ROOT) for d, _, names in os.walk(ROOT)
                 if not any(p in d for p in (".venv", ".git", "build", "node_modules")) for f in names if f.endswith(".md")]
    return sorted(files)


def outside_paths(name: str, text: str) -> list[str]:
    """'file:line: what' for every path outside the repository in `text` (the Markdown file `name`)."""
    problems = []
    for number, line in enumerate(text.splitlines(), 1):
        for pattern in (ABSOLUTE, OUTSIDE):
            problems += [f"{name}:{number}: {m.group(0)!r}" for m in pattern.finditer(line)]
        for target in LINK.findall(line):
            if re.match(r"[a-z][a-z0-9+.-]*:|#", target):  # a URL (http:, mailto:) or an anchor in the same file
                continue
            path = os.path.normpath(os.path.join(ROOT, os.path.dirname(name), target.split("#")[0]))
            if os.path.relpath(path, ROOT).startswith("..") or not os.path.exists(path):
                problems.append(f"{name}:{number}: link {target!r} is not a file of the repository")
    return problems


@pytest.mark.parametrize("planted", [
    "the spec (`../shared/thesis.md`)", "see thesis.md, sec. 6.4", "a scratch file /tmp/run.json",
    "results in /work/main/results", "~/notes.txt", "/home/me/bauv", "[the thesis](../../shared/x.pdf)",
    "[gone](docs/nothing_here.md)", "[up](../README.md)", "<file:///srv/x>"])
def test_the_checker_finds_each_kind_of_outside_path(planted):
    assert outside_paths("README.md", f"text before, {planted}, text after\n")


def test_the_checker_passes_what_is_inside_the_repository():
    fine = ("N m/rad, 0.5 rho l^4, https://example.org/tmp/x, [model](docs/model.md#readings), [here](#results), "
            "`cd build/mutation && ../../.venv/bin/python`, [rl](../docs/rl.md) from agents/\n")
    assert outside_paths("README.md", fine.replace("[rl](../docs/rl.md) from agents/", "")) == []
    assert outside_paths("agents/README.md", "[rl](../docs/rl.md)\n") == []


@pytest.mark.parametrize("name", tracked_markdown())
def test_no_markdown_file_cites_a_path_outside_the_repository(name):
    with open(os.path.join(ROOT, name), encoding="utf-8") as handle:
        assert outside_paths(name, handle.read()) == []
