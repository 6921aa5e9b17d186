"""The package's modules import one another without a circle.

Every module under ``src/funicular`` is parsed (not imported) and each import naming a
module of the package becomes an edge of a directed graph, which must be acyclic. The
rules, strict where Python is:

- An import inside a function counts like one at the top of the module: deferring it
  hides a circle from the interpreter, not from the design. Only imports under ``if
  TYPE_CHECKING:`` are left out, since they never run.
- ``from P import n`` names the submodule ``P.n`` when there is one, and the package
  ``P`` itself (its ``__init__``) when ``n`` is a name defined there.
- Importing ``a.b.c`` runs the ``__init__`` of ``a`` and ``a.b`` first, so the importer
  depends on those packages too, except on the packages that enclose the importer
  itself: they are already being initialised when it runs, so reaching them starts no
  new import (a package whose ``__init__`` gathers its submodules' names is no circle).
  A module that asks an enclosing package for a name (``from .. import x`` where ``x``
  is defined in that ``__init__``) does depend on it, and that edge counts.
- ``importlib.import_module("...")`` with a literal name counts like an import, and so
  does, in a module with a module-level ``__getattr__`` (names loaded when first
  asked for), every string literal that names a module of the package, in full or
  (in a package's ``__init__``) relative to it. A name computed at run time (the
  command line's discovered sub-commands) is not seen.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "funicular"


def module_files(src: Path = SRC, package: str = PACKAGE) -> dict[str, Path]:
    """Every module of ``package`` under ``src``, by dotted name (a package by its own)."""
    found = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


class _Imports(ast.NodeVisitor):
    """The (module, names) pairs a module's import statements ask for, at any depth."""

    def __init__(self, name: str, is_package: bool):
        self.name = name
        self.is_package = is_package
        self.asked: list[tuple[str, tuple[str, ...]]] = []

    def visit_If(self, node: ast.If) -> None:
        if _is_type_checking(node.test):
            for child in node.orelse:
                self.visit(child)
            return
        self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self.asked.append((alias.name, ()))

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            here = self.name.split(".")
            if not self.is_package:
                here.pop()
            base = here[: len(here) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        self.asked.append((target, tuple(alias.name for alias in node.names)))

    def visit_Call(self, node: ast.Call) -> None:
        func = node.func
        named = (isinstance(func, ast.Attribute) and func.attr == "import_module") or (
            isinstance(func, ast.Name) and func.id == "import_module"
        )
        if named and node.args and isinstance(node.args[0], ast.Constant):
            if isinstance(node.args[0].value, str):
                self.asked.append((node.args[0].value, ()))
        self.generic_visit(node)


def _lazy_names(tree: ast.Module, name: str, is_package: bool, files: dict) -> list[str]:
    """The modules a module-level ``__getattr__`` may load: string literals naming them."""
    lazy = any(isinstance(n, ast.FunctionDef) and n.name == "__getattr__" for n in tree.body)
    if not lazy:
        return []
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            for candidate in (node.value, f"{name}.{node.value}" if is_package else None):
                if candidate in files:
                    found.append(candidate)
    return found


def _enclosing(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def import_graph(src: Path = SRC, package: str = PACKAGE) -> dict[str, set[str]]:
    """Module -> the modules of the package that importing it runs (rules above)."""
    files = module_files(src, package)
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        is_package = path.name == "__init__.py"
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        visitor = _Imports(name, is_package)
        visitor.visit(tree)
        visitor.asked += [(lazy, ()) for lazy in _lazy_names(tree, name, is_package, files)]
        mine = set(_enclosing(name)) | {name}
        edges: set[str] = set()
        for target, names in visitor.asked:
            if target not in files:
                continue
            # Running ``target`` (and the packages above it not already running) ...
            edges.update(m for m in (*_enclosing(target), target) if m not in mine)
            for alias in names:
                # ... then each submodule asked for, or the name from target's __init__.
                submodule = f"{target}.{alias}"
                edges.add(submodule if submodule in files else target)
            if not names:
                edges.add(target)
        edges.discard(name)
        graph[name] = edges
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One circle through each strongly connected group of modules (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        # Iterative depth-first search: the graph's depth must not meet the recursion limit.
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                group = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    group.append(member)
                    if member == node:
                        break
                if len(group) > 1:
                    groups.append(sorted(group))
    return sorted(_circle_in(graph, set(group)) for group in groups)


def _circle_in(graph: dict[str, set[str]], group: set[str]) -> list[str]:
    """A shortest circle from the group's first module back to itself, inside the group."""
    start = min(group)
    previous: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for child in sorted(graph[node] & group):
                if child == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return [*reversed(path), start]
                if child not in previous:
                    previous[child] = node
                    following.append(child)
        frontier = following
    raise AssertionError(f"no circle in the strongly connected group {sorted(group)}")


def test_the_graph_holds_the_imports_at_the_top_and_those_deferred():
    graph = import_graph()
    assert len(graph) > 100
    assert "funicular.solvers.force_density" in graph["funicular.solvers.static"]
    assert "funicular.linalg" in graph["funicular.solvers.force_density"]
    # deferred into the function that writes the summary
    assert "funicular.statics.determinacy" in graph["funicular.commands._common"]
    assert "funicular.statics" in graph["funicular.commands._common"]


def test_package_modules_form_no_import_circle():
    found = circles(import_graph())
    assert not found, "import circles:\n" + "\n".join(" -> ".join(c) for c in found)


CASES = {
    "a deferred import inside a function is still a dependency": (
        {"a.py": "from . import b\n", "b.py": "def f():\n    from .a import x\n"},
        [["pkg.a", "pkg.b", "pkg.a"]],
    ),
    "imports only a type checker runs are not": (
        {
            "a.py": "from . import b\n",
            "b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import x\n",
        },
        [],
    ),
    "a package gathering its submodules' names is no circle": (
        {"s/__init__.py": "from .m import f\n", "s/m.py": "from . import n\n", "s/n.py": ""},
        [],
    ),
    "a submodule asking its package's __init__ for a name is": (
        {"s/__init__.py": "from .m import f\nX = 1\n", "s/m.py": "from . import X\n"},
        [["pkg.s", "pkg.s.m", "pkg.s"]],
    ),
    "reaching into another package runs that package's __init__": (
        {
            "p/__init__.py": "from ..q import z\n",
            "p/a.py": "y = 1\n",
            "q/__init__.py": "from .b import z\n",
            "q/b.py": "from ..p.a import y\nz = y\n",
        },
        [["pkg.p", "pkg.q", "pkg.q.b", "pkg.p"]],
    ),
    "a literal importlib.import_module counts": (
        {"a.py": "import importlib\nimportlib.import_module('pkg.b')\n", "b.py": "import pkg.a\n"},
        [["pkg.a", "pkg.b", "pkg.a"]],
    ),
    "a name a package's __getattr__ loads counts": (
        {
            "__init__.py": "LAZY = ('a',)\ndef __getattr__(name):\n    pass\n",
            "a.py": "from . import VERSION\n",
        },
        [["pkg", "pkg.a", "pkg"]],
    ),
}


@pytest.mark.parametrize(("files", "expected"), list(CASES.values()), ids=list(CASES))
def test_the_rules_see_what_python_runs(tmp_path, files, expected):
    for relative, text in {"__init__.py": "", **files}.items():
        path = tmp_path / "pkg" / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    assert circles(import_graph(tmp_path, "pkg")) == expected
