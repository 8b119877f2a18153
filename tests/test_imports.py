"""The package's module graph: no import cycles, and a simulation that reads no files.

Both checks read the source with :mod:`ast` (nothing is imported), so they see
every import, also those inside functions (lazy imports still tie two modules
together: a cycle through one is a design cycle that only the call order keeps
working).  Imports under ``if TYPE_CHECKING:`` never run and are left out.
Importing ``eyeviewer.a.b`` also runs the package ``eyeviewer.a`` (its
``__init__``), so that is an edge too, unless the importer is inside ``eyeviewer.a``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import eyeviewer

ROOT = Path(eyeviewer.__file__).parent
PACKAGE = "eyeviewer"


def _modules() -> dict[str, Path]:
    mods = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        mods[".".join(parts)] = path
    return mods


MODULES = _modules()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement that can run (module level or in a function)."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            children: list[ast.AST] = list(node.orelse)
        else:
            children = list(ast.iter_child_nodes(node))
        for child in children:
            visit(child)

    visit(tree)
    return found


def _owner(name: str) -> str | None:
    """The package module a dotted name lives in (the longest existing prefix)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(module: str) -> set[str]:
    """The package's modules that ``module`` imports (with the packages that runs)."""
    path = MODULES[module]
    is_pkg = path.name == "__init__.py"
    here = module if is_pkg else module.rpartition(".")[0]
    targets: set[str] = set()
    for node in _import_nodes(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            base = here
            for _ in range(node.level - 1 if node.level else 0):
                base = base.rpartition(".")[0]
            full = (f"{base}.{node.module}" if node.level and node.module else
                    base if node.level else node.module or "")
            names = [f"{full}.{a.name}" if f"{full}.{a.name}" in MODULES else full
                     for a in node.names]
        for name in names:
            owner = _owner(name) if name.split(".")[0] == PACKAGE else None
            if owner is None:
                continue
            targets.add(owner)
            parent = owner.rpartition(".")[0]     # the packages that importing it runs
            while parent and not (module == parent or module.startswith(parent + ".")):
                targets.add(parent)
                parent = parent.rpartition(".")[0]
    targets.discard(module)
    return targets


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each as
    a list of its modules, sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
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

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def _path(graph: dict[str, set[str]], comp: list[str]) -> str:
    """One cycle through a component, ``a -> b -> a``, for the failure message."""
    start, members = comp[0], set(comp)
    prev: dict[str, str] = {}
    todo, seen = [start], {start}
    while todo:
        v = todo.pop(0)
        for w in sorted(graph[v] & members):
            if w == start:
                chain = [v]
                while chain[-1] != start:
                    chain.append(prev[chain[-1]])
                return " -> ".join([*reversed(chain), start])
            if w not in seen:
                seen.add(w)
                prev[w] = v
                todo.append(w)
    return ", ".join(comp)  # pragma: no cover


GRAPH = {m: imports_of(m) for m in MODULES}


def test_the_graph_sees_relative_absolute_and_lazy_imports():
    """The parser finds what the checks rely on (so an empty graph cannot pass)."""
    assert "eyeviewer.sim.sources" in GRAPH["eyeviewer.sim.timeline"]        # from .sources
    assert "eyeviewer.sim.params" in GRAPH["eyeviewer.sim.sources"]          # in a function
    assert "eyeviewer.io.presets" in GRAPH["eyeviewer.cli"]                  # lazy, from .io
    assert "eyeviewer.io" in GRAPH["eyeviewer.cli"]                          # the package runs
    assert "eyeviewer.sim" not in GRAPH["eyeviewer.sim.timeline"]            # its own package
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _path({"a": {"b"}, "b": {"c"}, "c": {"a"}}, ["a", "b", "c"]) == "a -> b -> c -> a"


def test_no_import_cycles():
    found = cycles(GRAPH)
    assert not found, "import cycles: " + "; ".join(_path(GRAPH, c) for c in found)


# ------------------------------------------------------- the simulation reads no files
SIM = sorted(m for m in MODULES if m == "eyeviewer.sim" or m.startswith("eyeviewer.sim."))

#: what sim may import besides itself: numpy, scipy and stdlib modules that touch no
#: files and parse no command lines
SIM_ALLOWED = {"numpy", "scipy", "__future__", "math", "dataclasses", "typing", "functools",
               "collections", "itertools", "enum", "abc", "bisect", "heapq", "numbers",
               "operator", "warnings",
               # sim/__init__ loads its names on first use (import_module of its own modules)
               "importlib"}

#: calls that read or write files (``Path.read_text``, ``np.load``, ``tomllib.load``, ...)
FILE_CALLS = {"open", "read_text", "read_bytes", "write_text", "write_bytes", "load", "dump",
              "save", "savez", "savez_compressed", "savetxt", "loadtxt", "genfromtxt",
              "fromfile", "tofile", "memmap", "mkdir", "unlink", "touch", "iterdir", "glob",
              "exists", "is_file", "is_dir", "listdir"}


def file_io_in(source: str, filename: str = "<source>") -> list[str]:
    """``line: what`` for each import outside :data:`SIM_ALLOWED` or call in
    :data:`FILE_CALLS` (as a plain name or an attribute) in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            mods = [] if node.level else [node.module or ""]
        else:
            mods = []
        found += [f"{node.lineno}: import {m}" for m in mods
                  if m.split(".")[0] not in SIM_ALLOWED]
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) \
                else None
            if name in FILE_CALLS:
                found.append(f"{node.lineno}: {ast.unparse(f)}(...)")
    return found


def test_the_file_io_check_can_fail():
    bad = ("from pathlib import Path\nimport tomllib\nimport numpy as np\n"
           "def f(p):\n    a = open(p).read()\n    b = Path(p).read_text()\n"
           "    return np.load(p), tomllib.load(p)\n")
    assert sorted(h.split(":")[0] for h in file_io_in(bad)) == ["1", "2", "5", "6", "7", "7"]
    assert file_io_in("import numpy as np\nfrom .detect import detect\nx = np.zeros(3)\n") == []


@pytest.mark.parametrize("module", SIM)
def test_sim_does_no_file_io(module):
    """eyeviewer.sim computes only: readers live in eyeviewer.io, specs in source_spec."""
    path = MODULES[module]
    hits = file_io_in(path.read_text(encoding="utf-8"), str(path))
    assert not hits, f"{path.name} does file IO or imports what does: " + "; ".join(hits)


#: the package's modules sim may import: the error hierarchy (standard library only)
SIM_PACKAGE_ALLOWED = {"eyeviewer.errors"}


@pytest.mark.parametrize("module", SIM)
def test_sim_imports_nothing_else_of_the_package(module):
    outside = {m for m in GRAPH[module] if not (m == "eyeviewer.sim" or
                                                  m.startswith("eyeviewer.sim."))
               and m not in SIM_PACKAGE_ALLOWED}
    assert not outside, f"{module} imports {sorted(outside)}"
