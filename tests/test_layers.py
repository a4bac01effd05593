"""The house's import graph: a DAG whose imports run down the layers of rodsim's folders.

Each folder of ``rodsim/`` is a layer, stated in its ``__init__.py`` docstring
(``Layer 3: imports from ...``); a module imports only from its own folder or the folders of
lower layers.  The tree is the rule: docs/architecture.md's table and pyproject.toml's packages
are checked against the folders.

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
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LAYER_LINE = re.compile(r"^Layer (\d+)\b", re.M)
"""How a folder's ``__init__.py`` docstring states its layer (``Layer 3: imports from ...``)."""


def folder_layers(root: Path | None = None) -> dict[str, int]:
    """Each folder of ``rodsim/`` by its import name, and the layer its docstring states (-1:
    none)."""
    return dict(_folder_layers(root or ROOT))


@cache
def _folder_layers(root: Path) -> tuple[tuple[str, int], ...]:
    out = {}
    for init in sorted(root.joinpath("rodsim").glob("*/__init__.py")):
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        m = LAYER_LINE.search(doc)
        out[f"rodsim.{init.parent.name}"] = int(m.group(1)) if m else -1
    return tuple(out.items())


FRONT_DOORS = ("rodsim", "rodsim.__main__", "rodsim.cli")
"""Beside the folders' modules: the package's face, ``python -m rodsim`` and the command line,
in the top layer with :mod:`rodsim.api`."""


DEFERRABLE: dict[str, str] = {
    "rodsim.kernels.jit": "numba: loading the kernels costs a second, and a numpy run never does",
    "numba": "only where the kernels are built ahead of time (rodsim.kernels.build)",
    "numba.pycc": "only where the kernels are built ahead of time (rodsim.kernels.build)",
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
    "subprocess": "git rev-parse HEAD, once per process, for meta.json (provenance)",
    "pandas": "0.4 to 0.6 s to import: a run's tables are rodsim.core.table's, pandas shows them",
    "rodsim.api": "the package's face loads the API on first use: import rodsim stays fast",
    "rodsim.sweeps.campaign": "a sweep's machinery (multiprocessing: 25 ms), which one run skips",
    "rodsim.sweeps.executors": "the process pool and dask, likewise (rodsim.sweeps.campaign)",
    "rodsim.bifurcation.steady_ring": "ring.method steady only (the wave's continuation, 6 ms)",
    "rodsim.runs.snap_onset": "rodsim onset only",
    "rodsim.bifurcation.regime_boundary": "rodsim boundary only",
    "rodsim.bifurcation.ring_boundary": "rodsim boundary, and where a steady ring's branch ends",
    "rodsim.bifurcation.cycle": "rodsim cycle only (it imports scipy.sparse.linalg: 0.1 s)",
    "rodsim.bifurcation.cycle_branch": "rodsim cycle --along only, with rodsim.bifurcation.cycle",
    "rodsim.runs.example_configs": "rodsim init only",
    "rodsim.api.drawing": "the package's face loads the figures' API on first use, like rodsim.api",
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
    """The layer of ``module``: its folder's, or the top one for the front doors."""
    layers = folder_layers(ROOT)
    if module in FRONT_DOORS or module.startswith(FRONT):
        return max(layers.values(), default=0)
    for folder, n in layers.items():
        if module == folder or module.startswith(folder + "."):
            return n if n >= 0 else None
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


def test_the_folders_are_one_chain_of_layers():
    """Each folder states one layer, the layers are 0, 1, ... once each, and the API is the top."""
    layers = folder_layers()
    assert -1 not in layers.values(), [f for f, n in layers.items() if n < 0]
    assert sorted(layers.values()) == list(range(len(layers)))
    assert max(layers, key=layers.get) == "rodsim.api"


def test_no_module_outside_the_folders():
    """rodsim/ holds folders; only the package's face and ``python -m rodsim`` lie beside them."""
    loose = sorted(p.name for p in (ROOT / "rodsim").glob("*.py"))
    assert loose == ["__init__.py", "__main__.py"]


def test_every_folder_is_installed():
    """pyproject.toml lists every folder as a package (an install without one would fail)."""
    text = (ROOT / "pyproject.toml").read_text()
    listed = re.search(r"^packages = \[(.*?)\]", text, re.S | re.M)
    assert listed
    packages = re.findall(r'"([\w.]+)"', listed.group(1))
    assert set(folder_layers()) <= set(packages)


def test_the_architecture_document_shows_these_layers():
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = re.search(r"<!-- layers -->\n(.*?)<!-- /layers -->", text, re.S)
    assert block, "docs/architecture.md: no <!-- layers --> block"
    documented = {}
    for line in block.group(1).splitlines():
        m = re.match(r"^\| (\d+) \| `([\w.]+)/` \| (.*) \|$", line)
        if m:
            documented[f"rodsim.{m.group(2)}"] = (
                int(m.group(1)),
                set(re.findall(r"`(\w+)`", m.group(3))),
            )
    modules = build_graph().modules
    for folder, n in folder_layers().items():
        inside = {m.rsplit(".", 1)[1] for m in modules if m.startswith(folder + ".")}
        assert documented.get(folder) == (n, inside), folder
    assert len(documented) == len(folder_layers())


def test_the_checks_catch_what_they_forbid(tmp_path, monkeypatch):
    """The graph's checks on a small house that breaks each rule once."""
    pkg = tmp_path / "rodsim"
    for folder, n in (("core", 0), ("kernels", 1), ("runs", 2), ("scenes", 3), ("api", 4)):
        (pkg / folder).mkdir(parents=True)
        (pkg / folder / "__init__.py").write_text(f'"""{folder}.\n\nLayer {n}: below.\n"""\n')
    (tmp_path / "cli").mkdir()
    files = {
        "__init__.py": "",
        "core/rod.py": "import numpy\n\ndef f():\n    from rodsim.runs import config\n",
        "runs/config.py": "from rodsim.core.rod import _hidden\nfrom rodsim.scenes import ring\n",
        "scenes/ring.py": "from rodsim.runs import config\n",
        "kernels/jit.py": "",
        "kernels/backend.py": (
            "def k():\n    from rodsim.kernels import jit\n    import matplotlib\n"
        ),
        "api/outputs.py": "from rodsim.core import rod\nrod._secret()\n",
    }
    for rel, text in files.items():
        (pkg / rel).write_text(text)
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    graph = build_graph()
    edges = graph.edges()
    assert circles(edges) == [["rodsim.core.rod", "rodsim.runs.config", "rodsim.scenes.ring"]]
    assert sorted(p[1] for p in graph.private) == [
        "rodsim.core.rod._hidden",
        "rodsim.core.rod._secret",
    ]
    late = {i.target for i in graph.imports if i.deferred and not _deferrable(i.target)}
    assert late == {"rodsim.runs.config"}  # the kernels and matplotlib may wait
    up = [i for i in graph.imports if i.target in graph.modules]
    assert any(layer_of(i.target) > layer_of(i.source) for i in up)  # rod -> config
    assert layer_of("rodsim.cli.main") == 4 and layer_of("rodsim.scenes.ring") == 3
    (pkg / "scenes" / "__init__.py").write_text('"""No layer stated."""\n')
    _folder_layers.cache_clear()
    assert layer_of("rodsim.scenes.ring") is None


def _deferrable(target: str) -> bool:
    return any(target == d or target.startswith(d + ".") for d in DEFERRABLE)


def _layer_name(module: str) -> str:
    n = layer_of(module)
    return next((f for f, k in folder_layers().items() if k == n), f"layer {n}")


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
    for name, i in sorted(folder_layers().items(), key=lambda kv: kv[1]):
        mods = [m for m in graph.modules if layer_of(m) == i]
        lines.append(f"{i} {name}: {len(mods)} modules")
    if show_edges:
        for src in sorted(edges):
            for dst in sorted(edges[src]):
                lines.append(f"  {src} -> {dst}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(report("--edges" in sys.argv))
