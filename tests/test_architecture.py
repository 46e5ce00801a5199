"""One-way stairs (docs/architecture.md): bauv_gym <- baselines <- agents <- benchmarks.

Every import of every module of the four packages, at module level or inside a function, is read
with `ast` (imports under `if TYPE_CHECKING:` aside: they never run). A module may import its own
floor or a lower one, never a higher one, and the files of one package import each other without a
circle. A negative control runs the checker on synthetic sources with an upward import and a circle.
"""

from __future__ import annotations

import ast
import os

FLOORS = ("bauv_gym", "baselines", "agents", "benchmarks")  # lowest first
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(tree: ast.AST):
    """Every Import / ImportFrom node, skipping the bodies of `if TYPE_CHECKING:` (their `else:` runs)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        stack.extend(ast.iter_child_nodes(node))


def _resolve(name: str, modules: set[str]) -> str | None:
    """The longest prefix of dotted `name` that is one of `modules` (a submodule wins over its package)."""
    parts = name.split(".")
    for end in range(len(parts), 0, -1):
        candidate = ".".join(parts[:end])
        if candidate in modules:
            return candidate
    return None


def import_edges(sources: dict[str, str], packages: set[str]) -> dict[str, set[str]]:
    """Module -> the modules among `sources` it imports. `sources`: dotted name -> source text;
    `packages`: the names that are packages (an `__init__.py`), for relative imports."""
    modules = set(sources)
    edges: dict[str, set[str]] = {m: set() for m in modules}
    for module, text in sources.items():
        package = module if module in packages else module.rpartition(".")[0]
        for node in _import_nodes(ast.parse(text, filename=module)):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")
                    anchor = anchor[:len(anchor) - (node.level - 1)]
                    base = ".".join(anchor + ([base] if base else []))
                # `from pkg import name`: the submodule pkg.name if there is one, else pkg itself
                targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base for alias in node.names]
            for target in targets:
                resolved = _resolve(target, modules)
                if resolved is not None and resolved != module:
                    edges[module].add(resolved)
    return edges


def upward_imports(edges: dict[str, set[str]], floors: tuple[str, ...] = FLOORS) -> list[str]:
    """'a.x -> b.y' for every import of a higher floor than the importer's."""
    floor = {name: i for i, name in enumerate(floors)}
    found = []
    for module, targets in sorted(edges.items()):
        for target in sorted(targets):
            here, there = floor.get(module.split(".")[0]), floor.get(target.split(".")[0])
            if here is not None and there is not None and there > here:
                found.append(f"{module} -> {target}")
    return found


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module among imports within one package (Tarjan)."""
    graph = {m: {t for t in ts if t.split(".")[0] == m.split(".")[0]} for m, ts in edges.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:  # recursion depth <= modules of one package: a few dozen
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def repo_sources(root: str = ROOT, floors: tuple[str, ...] = FLOORS) -> tuple[dict[str, str], set[str]]:
    sources, packages = {}, set()
    for top in floors:
        for folder, dirs, files in os.walk(os.path.join(root, top)):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            if "__init__.py" not in files:
                continue  # data folders (agents/models, ...), not packages
            package = os.path.relpath(folder, root).replace(os.sep, ".")
            packages.add(package)
            for name in sorted(files):
                if name.endswith(".py"):
                    module = package if name == "__init__.py" else f"{package}.{name[:-3]}"
                    with open(os.path.join(folder, name), encoding="utf-8") as fh:
                        sources[module] = fh.read()
    return sources, packages


def test_no_upward_import_and_no_circle():
    sources, packages = repo_sources()
    assert {"bauv_gym.residual", "baselines.servo", "agents.train", "benchmarks.compare"} <= set(sources)
    edges = import_edges(sources, packages)
    assert "bauv_gym.envs" in edges["bauv_gym.wrappers"]  # the parser sees the imports it must judge
    assert upward_imports(edges) == []
    assert cycles(edges) == []


def test_the_checker_finds_an_upward_import_and_a_circle():
    """Negative control: synthetic modules with each kind of violation, hidden the ways real ones hide."""
    sources = {
        "low": "",
        "low.a": "def f():\n    from high.tools import x  # lazy, inside a function\n    return x\n",
        "low.b": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import high.tools\nelse:\n    from . import c\n",
        "low.c": "import low.b\n",  # low.b <-> low.c: a circle through the `else:` of TYPE_CHECKING
        "mid": "from low import a\n",
        "high": "",
        "high.tools": "x = 1\nimport low.a\n",
        "high.p": "from .q import y\n",
        "high.q": "from . import p\n",
    }
    edges = import_edges(sources, packages={"low", "mid", "high"})
    assert edges["low.b"] == {"low.c"}  # the TYPE_CHECKING import is left out
    assert edges["mid"] == {"low.a"}
    assert upward_imports(edges, floors=("low", "mid", "high")) == ["low.a -> high.tools"]
    assert cycles(edges) == [["high.p", "high.q"], ["low.b", "low.c"]]


def test_import_bauv_gym_loads_no_higher_floor():
    """The residual ids name their entry point in baselines by a string: gymnasium imports it on make only."""
    import subprocess
    import sys

    code = "import sys, bauv_gym; print(sorted({m.split('.')[0] for m in sys.modules} & {'baselines', 'agents', 'benchmarks'}))"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
