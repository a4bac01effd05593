"""The house's import graph: a DAG whose imports run down the layers of docs/architecture.md.

The graph is built from the source (``ast``), over ``rodsim/`` and the command line
(``cli/``, installed as ``rodsim.cli``), with every import counted wherever it stands: an
import inside a function that dodges a circle at import time is still a circle.  The test
fails on

* a circle of modules;
* an import from a higher layer into a lower one;
* a module of no layer;
* a private name (``_x``) taken from another module, by ``from m import _x`` or ``m._x``;
* an import inside a function, except of an optional or heavy dependency
  (:data:`DEFERRABLE`), or in the command line, which loads the library when a command runs
  so that ``--help`` stays fast.

``python tests/test_layers.py`` prints the graph: its depth, its edges and each module's
layer (``--edges`` lists the edges).
"""

from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LAYERS: dict[str, tuple[str, ...]] = {
    "foundations": (
        "rodsim.conventions",
        "rodsim.status",
        "rodsim.registry",
        "rodsim.records",
        "rodsim.safeyaml",
        "rodsim.version",
        "rodsim.provenance",
        "rodsim.roots",
        "rodsim.table",
    ),
    "numerics": (
        "rodsim.rod",
        "rodsim.constraints",
        "rodsim.linalg",
        "rodsim.stability",
        "rodsim.equilibrium",
        "rodsim.light",
        "rodsim.prescribed",
        "rodsim.kernels",
        "rodsim.kernel_signatures",
        "rodsim.aot",
        "rodsim.aot_build",
        "rodsim.backend",
        "rodsim.table_text",
        "rodsim.elastica",
        "rodsim.theory",
    ),
    "models": (
        "rodsim.dynamics",
        "rodsim.steppers",
        "rodsim.timeloop",
        "rodsim.global_error",
        "rodsim.mesh_error",
        "rodsim.accuracy",
        "rodsim.ring_geometry",
        "rodsim.travelling",
        "rodsim.continuation",
        "rodsim.lit_state",
        "rodsim.lit_boundary",
    ),
    "scenes": (
        "rodsim.scenes",
        "rodsim.scenes.base",
        "rodsim.scenes.snap",
        "rodsim.scenes.clamped",
        "rodsim.scenes.ring",
    ),
    "runs": (
        "rodsim.config",
        "rodsim.arguments",
        "rodsim.grid",
        "rodsim.schema_table",
        "rodsim.example_configs",
        "rodsim.runner",
        "rodsim.accuracy_plan",
        "rodsim.steady_ring",
        "rodsim.snap_onset",
        "rodsim.regime_boundary",
        "rodsim.ring_boundary",
    ),
    "files and sweeps": (
        "rodsim.outputs",
        "rodsim.jobs",
        "rodsim.campaign",
        "rodsim.executors",
        "rodsim.worker",
        "rodsim.warmup",
        "rodsim.plots",
        "rodsim.run_plots",
        "rodsim.sweep_plots",
        "rodsim.figures",
        "rodsim.notebook",
    ),
    "front doors": (
        "rodsim.api",
        "rodsim.drawing",
        "rodsim",
        "rodsim.__main__",
        "rodsim.cli",
        "rodsim.cli.*",
    ),
}
"""The layers, from the bottom up; a module imports only from its own layer or below."""

DEFERRABLE: dict[str, str] = {
    "rodsim.kernels": "numba: loading the kernels costs a second, and a numpy run never does",
    "numba": "only where the kernels are built ahead of time (rodsim.aot_build)",
    "numba.pycc": "only where the kernels are built ahead of time (rodsim.aot_build)",
    "scipy.interpolate": "the numpy contact only; it imports scipy.optimize (0.7 s)",
    "scipy.linalg": "LAPACK for the numpy backend and the ring's wave; 0.2 to 0.4 s to import",
    "scipy.special": "the elastica's elliptic functions only; 0.1 to 0.4 s to import",
    "matplotlib": "optional (rodsim[plot]), and slow to import",
    "PIL": "optional, with matplotlib",
    "IPython": "a notebook's own, imported only to show a figure in one",
    "dask": "optional (rodsim[dask])",
    "distributed": "optional (rodsim[dask])",
    "fcntl": "POSIX only",
    "tqdm": "a sweep's progress bar only; tqdm.auto imports asyncio (0.1 s)",
    "importlib.metadata": "a version where no wheel metadata lies beside the package (provenance)",
    "subprocess": "git rev-parse, only where .git's files do not say the commit (provenance)",
    "pandas": "0.4 to 0.6 s to import: a run's tables are rodsim.table's, pandas only shows them",
    "rodsim.api": "the package's face loads the API on first use: import rodsim stays fast",
    "rodsim.campaign": "a sweep's machinery (multiprocessing: 25 ms), which a single run skips",
    "rodsim.executors": "the process pool and dask, likewise (rodsim.campaign)",
    "rodsim.steady_ring": "ring.method steady only (the wave's continuation, 6 ms)",
    "rodsim.snap_onset": "rodsim onset only",
    "rodsim.regime_boundary": "rodsim boundary only",
    "rodsim.ring_boundary": "rodsim boundary, and the end of a steady ring's branch, only",
    "rodsim.example_configs": "rodsim init only",
    "rodsim.drawing": "the package's face loads the figures' API on first use, like rodsim.api",
}
"""What may be imported inside a function, and why."""

FRONT = "rodsim.cli."


@dataclass
class Import:
    source: str
    target: str
    line: int
    names: tuple[str, ...] = ()
    deferred: bool = False


@dataclass
class Graph:
    modules: dict[str, Path]
    imports: list[Import] = field(default_factory=list)
    private: list[tuple[str, str, int]] = field(default_factory=list)

    def edges(self) -> dict[str, set[str]]:
        out: dict[str, set[str]] = {m: set() for m in self.modules}
        for imp in self.imports:
            if imp.target in self.modules and imp.target != imp.source:
                out[imp.source].add(imp.target)
        return out


def module_names() -> dict[str, Path]:
    """Every module of the house by its import name (``cli/`` is ``rodsim.cli``)."""
    out = {}
    for base, package in ((ROOT / "rodsim", "rodsim"), (ROOT / "cli", "rodsim.cli")):
        for path in sorted(base.rglob("*.py")):
            parts = path.relative_to(base).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join((package, *parts))] = path
    return out


class _Reader(ast.NodeVisitor):
    """The imports of one module, and its uses of another module's private names."""

    def __init__(self, graph: Graph, name: str, is_package: bool) -> None:
        self.graph, self.name, self.is_package = graph, name, is_package
        self.depth = 0  # > 0 inside a function
        self.aliases: dict[str, str] = {}  # local name -> house module

    def _base(self, node: ast.ImportFrom) -> str:
        if not node.level:
            return node.module or ""
        parts = self.name.split(".")
        if not self.is_package:
            parts = parts[:-1]
        parts = parts[: len(parts) - (node.level - 1)]
        return ".".join(parts + ([node.module] if node.module else []))

    def _add(self, target: str, node: ast.AST, names: tuple[str, ...] = ()) -> None:
        self.graph.imports.append(Import(self.name, target, node.lineno, names, self.depth > 0))

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self._add(alias.name, node)
            if alias.name in self.graph.modules:
                self.aliases[alias.asname or alias.name] = alias.name

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        base = self._base(node)
        modules = self.graph.modules
        for alias in node.names:
            full = f"{base}.{alias.name}"
            if full in modules:  # a submodule: from rodsim import rod
                self._add(full, node)
                self.aliases[alias.asname or alias.name] = full
                continue
            self._add(base, node, (alias.name,))
            if base in modules and _private(alias.name):
                self.graph.private.append((self.name, f"{base}.{alias.name}", node.lineno))

    def visit_Attribute(self, node: ast.Attribute) -> None:
        if isinstance(node.value, ast.Name) and node.value.id in self.aliases:
            target = self.aliases[node.value.id]
            if target != self.name and _private(node.attr):
                self.graph.private.append((self.name, f"{target}.{node.attr}", node.lineno))
        self.generic_visit(node)

    def _function(self, node: ast.AST) -> None:
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = _function


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def build_graph() -> Graph:
    graph = Graph(module_names())
    for name, path in graph.modules.items():
        tree = ast.parse(path.read_text(), str(path))
        _Reader(graph, name, path.name == "__init__.py").visit(tree)
    return graph


def layer_of(module: str) -> int | None:
    for i, members in enumerate(LAYERS.values()):
        for m in members:
            if module == m or (m.endswith(".*") and module.startswith(m[:-1])):
                return i
    return None


def circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(1000, 10 * len(edges)))
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def depth(edges: dict[str, set[str]]) -> int:
    """The number of modules on the longest import chain (a circle counts as one module)."""
    comp = {v: i for i, c in enumerate(circles(edges)) for v in c}
    memo: dict[str, int] = {}

    def chain(v: str, seen: frozenset) -> int:
        if v in memo:
            return memo[v]
        key = comp.get(v)
        best = 0
        for w in edges[v]:
            if w in seen or (key is not None and comp.get(w) == key):
                continue
            best = max(best, chain(w, seen | {w}))
        memo[v] = best + 1
        return best + 1

    return max(chain(v, frozenset({v})) for v in edges)


# ------------------------------------------------------------------------------ the tests


def test_every_module_has_a_layer():
    graph = build_graph()
    assert [m for m in graph.modules if layer_of(m) is None] == []


def test_no_circles():
    found = circles(build_graph().edges())
    assert found == [], "import circles: " + "; ".join(" <-> ".join(c) for c in found)


def test_imports_run_down_the_layers():
    graph = build_graph()
    upward = [
        f"{i.source}:{i.line} imports {i.target} ({_layer_name(i.target)} above "
        f"{_layer_name(i.source)})"
        for i in graph.imports
        if i.target in graph.modules and layer_of(i.target) > layer_of(i.source)
    ]
    assert upward == []


def test_no_private_names_across_modules():
    assert build_graph().private == []


def test_imports_at_the_top_of_the_file():
    graph = build_graph()
    late = [
        f"{i.source}:{i.line} imports {i.target} inside a function"
        for i in graph.imports
        if i.deferred and not i.source.startswith(FRONT) and not _deferrable(i.target)
    ]
    assert late == []


def test_the_architecture_document_shows_these_layers():
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = re.search(r"<!-- layers -->\n(.*?)<!-- /layers -->", text, re.S)
    assert block, "docs/architecture.md: no <!-- layers --> block"
    documented = {}
    for line in block.group(1).splitlines():
        m = re.match(r"^\| (\d) \| ([a-z ]+) \| (.*) \|$", line)
        if m:
            documented[m.group(2)] = tuple(re.findall(r"`([\w.*]+)`", m.group(3)))
    assert list(documented) == list(LAYERS)
    for name, members in LAYERS.items():
        assert documented[name] == members, name


def test_the_checks_catch_what_they_forbid(tmp_path, monkeypatch):
    """The graph's checks on a small house that breaks each rule once."""
    pkg = tmp_path / "rodsim"
    (pkg / "scenes").mkdir(parents=True)
    (tmp_path / "cli").mkdir()
    files = {
        "__init__.py": "",
        "rod.py": "import numpy\n\ndef f():\n    from rodsim import config\n",
        "config.py": "from rodsim.rod import _hidden\nfrom rodsim import scenes\n",
        "scenes/__init__.py": "from rodsim import config\n",
        "kernels.py": "",
        "backend.py": "def k():\n    from rodsim import kernels\n    import matplotlib\n",
        "outputs.py": "from rodsim import rod\nrod._secret()\n",
    }
    for rel, text in files.items():
        (pkg / rel).write_text(text)
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    graph = build_graph()
    edges = graph.edges()
    assert circles(edges) == [["rodsim.config", "rodsim.rod", "rodsim.scenes"]]
    assert sorted(p[1] for p in graph.private) == ["rodsim.rod._hidden", "rodsim.rod._secret"]
    late = {i.target for i in graph.imports if i.deferred and not _deferrable(i.target)}
    assert late == {"rodsim.config"}  # the kernels and matplotlib may wait
    up = [i for i in graph.imports if i.target in graph.modules]
    assert any(layer_of(i.target) > layer_of(i.source) for i in up)  # rod -> config


def _deferrable(target: str) -> bool:
    return any(target == d or target.startswith(d + ".") for d in DEFERRABLE)


def _layer_name(module: str) -> str:
    return list(LAYERS)[layer_of(module)]


def report(show_edges: bool = False) -> str:
    graph = build_graph()
    edges = graph.edges()
    n_edges = sum(len(v) for v in edges.values())
    lines = [
        f"{len(graph.modules)} modules, {n_edges} import edges, depth {depth(edges)} "
        f"(modules on the longest chain), {len(circles(edges))} circle(s)",
    ]
    for c in circles(edges):
        lines.append("circle: " + ", ".join(c))
    for i, name in enumerate(LAYERS):
        mods = [m for m in graph.modules if layer_of(m) == i]
        lines.append(f"{name}: {len(mods)} modules")
    if show_edges:
        for src in sorted(edges):
            for dst in sorted(edges[src]):
                lines.append(f"  {src} -> {dst}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(report("--edges" in sys.argv))
