"""Structure of the package, read from the source: no import circle, no private name shared.

The import graph is built from the ``ast`` of every module under ``src/locomotor`` (the copy
that ``import locomotor`` finds), without importing any of them:

* an edge ``a -> b`` for every ``import locomotor.b`` / ``from locomotor.b import x`` /
  relative ``from .b import x`` in ``a`` (``from p import m``, ``m`` a module of package
  ``p``, is an edge to ``p.m``; a name defined in a package's ``__init__`` is an edge to the
  package);
* imports inside functions count as much as those at the top: a circle closed by a deferred
  import is still a circle, only one that fails at run time instead of import time;
* imports under ``if TYPE_CHECKING:`` count too: a type-only import is still a dependency of
  the design, and counting it keeps ``TYPE_CHECKING`` from being a way to hide a circle;
* the implicit import of a module's parent packages is not an edge (Python always runs a
  package's ``__init__`` before its modules, so that would make every package that imports
  one of its modules a circle).
"""

from __future__ import annotations

import ast
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import locomotor

PACKAGE = "locomotor"
SOURCE = Path(locomotor.__file__).resolve().parent.parent  # the folder holding the package


@dataclass(frozen=True)
class Import:
    """One import of one of the package's modules, at one line of another module.

    Attributes:
        importer: The module that imports.
        line: Line of the import statement.
        module: The module imported from (absolute).
        names: ``(name, local name)`` of ``from module import name as local``; for
            ``import module [as local]`` a single ``("", local)``, local None without ``as``.
    """

    importer: str
    line: int
    module: str
    names: tuple[tuple[str, str | None], ...]


def module_files(source: Path) -> dict[str, tuple[Path, bool]]:
    """Every module of the package by dotted name: its file and whether it is a package."""
    modules = {}
    for path in sorted((source / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(source).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        modules[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    return modules


def imported_module(importer: str, is_package: bool, node: ast.ImportFrom) -> str | None:
    """The absolute name of the module a ``from ... import`` reads (None: outside any package)."""
    if node.level == 0:
        return node.module
    base = importer.split(".") if is_package else importer.split(".")[:-1]
    if node.level - 1 >= len(base):
        return None
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(importer: str, path: Path, is_package: bool) -> list[Import]:
    """Every import of the package's own modules in one module, wherever it stands."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found += [Import(importer, node.lineno, alias.name, (("", alias.asname),))
                      for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = imported_module(importer, is_package, node)
            if module is not None:
                names = tuple((alias.name, alias.asname or alias.name) for alias in node.names)
                found.append(Import(importer, node.lineno, module, names))
    return [i for i in found if i.module == PACKAGE or i.module.startswith(PACKAGE + ".")]


def targets(imp: Import, modules: dict[str, tuple[Path, bool]]) -> dict[str, str | None]:
    """The modules an import reads, each with the local name it binds to it (or None)."""
    found: dict[str, str | None] = {}
    for name, local in imp.names:
        submodule = f"{imp.module}.{name}"
        if name and submodule in modules:  # from package import module
            found[submodule] = local
            continue
        module = imp.module
        while module not in modules and "." in module:  # a name that is no module of ours
            module = module.rsplit(".", 1)[0]
        found.setdefault(module, local if not name else None)
    return found


def graph_edges(source: Path) -> dict[str, dict[str, int]]:
    """``edges[a][b]``: the first line at which module ``a`` imports module ``b``."""
    modules = module_files(source)
    edges: dict[str, dict[str, int]] = {name: {} for name in modules}
    for importer, (path, is_package) in modules.items():
        for imp in imports_of(importer, path, is_package):
            for target in targets(imp, modules):
                if target in modules and target != importer:
                    edges[importer].setdefault(target, imp.line)
    return edges


def strongly_connected(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """The groups of two or more modules that import each other, directly or not.

    Tarjan's algorithm, iterative (no recursion limit on a deep chain of imports).
    """
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    groups = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)

    for root in sorted(edges):
        if root in index:
            continue
        visit(root)
        work = [(root, iter(sorted(edges[root])))]
        while work:
            node, successors = work[-1]
            for successor in successors:
                if successor not in index:
                    visit(successor)
                    work.append((successor, iter(sorted(edges[successor]))))
                    break
                if successor in stack:
                    low[node] = min(low[node], index[successor])
            else:
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    group = stack[stack.index(node):]
                    del stack[stack.index(node):]
                    if len(group) > 1:
                        groups.append(sorted(group))
    return groups


def one_cycle(group: list[str], edges: dict[str, dict[str, int]]) -> list[str]:
    """A shortest circle through the group's first module (breadth-first, inside the group)."""
    start = group[0]
    came_from: dict[str, str] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for successor in sorted(edges[node]):
            if successor == start:
                path = [node]
                while path[-1] != start:
                    path.append(came_from[path[-1]])
                return [*reversed(path), start]
            if successor in group and successor not in came_from:
                came_from[successor] = node
                queue.append(successor)
    raise AssertionError(f"no circle through {start}")  # every group has one


def cycles(source: Path) -> list[str]:
    """One circle of every group of modules that import each other, each import's line named."""
    edges = graph_edges(source)
    found = []
    for group in strongly_connected(edges):
        cycle = one_cycle(group, edges)
        steps = [f"{a} (line {edges[a][b]})" for a, b in zip(cycle, cycle[1:], strict=False)]
        found.append(f"{len(group)} modules, e.g. " + " -> ".join([*steps, cycle[-1]]))
    return found


def is_private(name: str) -> bool:
    """A leading underscore, and not a dunder such as ``__version__``."""
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def private_imports(source: Path) -> list[str]:
    """Every private name one module takes from another: ``from m import _x`` or ``m._x``."""
    modules = module_files(source)
    found = []
    for importer, (path, is_package) in modules.items():
        module_names = set()  # local names bound to another of the package's modules
        for imp in imports_of(importer, path, is_package):
            for module, local in targets(imp, modules).items():
                if local is not None and module != importer:
                    module_names.add(local)
            found += [f"{importer} (line {imp.line}): from {imp.module} import {name}"
                      for name, _ in imp.names if is_private(name) and imp.module != importer
                      and f"{imp.module}.{name}" not in modules]
        found += private_attributes(importer, path, module_names)
    return found


def private_attributes(importer: str, path: Path, module_names: set[str]) -> list[str]:
    """``m._x`` in ``importer``, where ``m`` is a local name of another module of the package."""
    return [f"{importer} (line {node.lineno}): {node.value.id}.{node.attr}"
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
            and node.value.id in module_names and is_private(node.attr)]


# --------------------------------------------------------------------------------------------
# The checks of the package
# --------------------------------------------------------------------------------------------


def test_no_import_circle_in_the_package():
    found = cycles(SOURCE)
    assert not found, "import circles:\n" + "\n".join(found)


def test_no_private_name_is_imported_from_another_module():
    found = private_imports(SOURCE)
    assert not found, "private names used across modules:\n" + "\n".join(found)


# --------------------------------------------------------------------------------------------
# The checks themselves, on small synthetic packages
# --------------------------------------------------------------------------------------------


def write_package(root: Path, files: dict[str, str]) -> Path:
    """A package ``locomotor`` under ``root`` with these modules (paths relative to it)."""
    for name, text in {"__init__.py": "", **files}.items():
        path = root / PACKAGE / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_a_layered_package_has_no_circle_and_shares_no_private_name(tmp_path):
    source = write_package(tmp_path, {
        "low.py": "_HIDDEN = 1\nPUBLIC = 2\n__version__ = '1'\n",
        "mid.py": "from locomotor.low import PUBLIC, __version__\nfrom locomotor.low import "
                  "PUBLIC as _local\n_OWN = 1\nprint(_OWN)\n",
        "top.py": "from locomotor import mid\nfrom . import low\nprint(mid.PUBLIC, low.PUBLIC)\n",
        "pkg/__init__.py": "from locomotor.pkg.part import f\n",  # a package imports its part
        "pkg/part.py": "from ..low import PUBLIC\ndef f():\n    return PUBLIC\n",
    })
    assert graph_edges(source)["locomotor.top"] == {"locomotor.mid": 1, "locomotor.low": 2}
    assert graph_edges(source)["locomotor.pkg.part"] == {"locomotor.low": 1}
    assert cycles(source) == []
    assert private_imports(source) == []


def test_a_circle_is_found_through_deferred_relative_and_type_checking_imports(tmp_path):
    source = write_package(tmp_path, {
        "a.py": "import locomotor.b\n",
        "b.py": "def late():\n    from locomotor import a\n    return a\n",
        "sub/__init__.py": "",
        "sub/x.py": "from .y import f\n",
        "sub/y.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                    "    from locomotor.sub.x import T\ndef f():\n    pass\n",
    })
    assert sorted(cycles(source)) == [
        "2 modules, e.g. locomotor.a (line 1) -> locomotor.b (line 2) -> locomotor.a",
        "2 modules, e.g. locomotor.sub.x (line 1) -> locomotor.sub.y (line 3) -> "
        "locomotor.sub.x",
    ]


def test_a_longer_circle_is_listed_once(tmp_path):
    source = write_package(tmp_path, {
        "a.py": "from locomotor.b import x\n", "b.py": "from locomotor.c import y\n",
        "c.py": "from locomotor.a import z\n", "d.py": "from locomotor.a import z\n",
    })
    assert cycles(source) == [
        "3 modules, e.g. locomotor.a (line 1) -> locomotor.b (line 1) -> locomotor.c "
        "(line 1) -> locomotor.a"
    ]


def test_every_way_of_taking_a_private_name_from_another_module_is_found(tmp_path):
    source = write_package(tmp_path, {
        "low.py": "_X = 1\n",
        "sub/__init__.py": "",
        "sub/m.py": "from locomotor.low import _X\nfrom ..low import _X as y\n"
                    "import locomotor.low as low_module\nfrom locomotor import low\n"
                    "def f():\n    return low_module._X + low._X\n",
    })
    assert sorted(private_imports(source)) == [
        "locomotor.sub.m (line 1): from locomotor.low import _X",
        "locomotor.sub.m (line 2): from locomotor.low import _X",
        "locomotor.sub.m (line 6): low._X",
        "locomotor.sub.m (line 6): low_module._X",
    ]
