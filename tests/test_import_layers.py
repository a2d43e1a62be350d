"""The import contract: every import in ``python/tripedal`` goes down the layers, and no two modules
import each other, directly or around a circle, at module level or inside a function.

Every ``import`` statement of every module is read (with :mod:`ast`, so without importing
anything): at module level, under ``if TYPE_CHECKING:`` and inside functions and methods, in the
forms ``import tripedal.x``, ``from tripedal.x import y``, ``from . import x`` and ``from ..x
import y``. A name imported from a package that is one of its modules counts as an import of that
module, any other as an import of the package's ``__init__``. Imports for annotations only (under
``if TYPE_CHECKING:``) obey the layers as well; they may close a circle only between modules of one
package, where nothing is imported at run time (``control.base``'s ``Controller.pi()`` is typed as
the ``PIController`` of ``control.pi``, which builds on it).

The layers, from the top; a module may import only modules of the layers below its own, or
modules of its own group (a layer's groups, separated by ``|``, do not import each other). A
package's entry covers its modules.

=====================  ==========================================================================
layer                  modules
=====================  ==========================================================================
entry                  ``__main__`` (``python -m tripedal``)
cli                    ``cli`` (the command line, its option groups, value types and exit codes)
facade                 ``tripedal`` itself (``__init__``: the public names of everything below)
presentation           ``figures``, ``drawing``, ``export``: they register the figure, drawing
                       and export methods of the layers below in ``_extensions``
experiments            ``mixed_table``, ``experiments`` (the paper's reproductions)
control | hardware     ``control`` | ``hardware`` (with its emulator, the virtual robot)
selection              ``selection`` (gait selection, the adaptive friction estimate)
plant                  ``plant`` (the simulated robot and camera the loop drives)
gait_map               ``gait_map`` (maps, Monte Carlo maps, friction estimates, the runner)
on the model           ``gaits`` | ``command`` | ``turbulence`` | ``kinematics`` | ``plotting``
                       | ``_schema`` | ``identify``
model                  ``model`` (simulation and ``Trajectory``)
params                 ``params`` (robot, gait, wind, steady state, events, solver options)
surface | paths        ``surface`` | ``paths``
foundation             ``_extensions``, ``_json``, ``_validation``, ``_files``, ``_futures``,
                       ``_version``, ``exceptions``, ``angles``, ``pixy`` (the camera's constants)
core                   ``_core`` (the Rust extension)
=====================  ==========================================================================

A module that is in no layer fails the test (place it in the table, here and in the README), as
does a layer violation or a circle, each named by its edges and the lines that make them.

The Rust crate is held to the same: its modules (``rust/src``, every ``use crate::...`` and
``crate::...`` path) form no circle. The ``#[cfg(test)]`` modules inside them (or in files of their own) are left out: they
may use ``fixtures``, the reference problems shared by the tests and the benchmarks, which are
built on ``simulate`` (code compiled only for tests, not a dependency of the library).
"""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "python" / "tripedal"
CRATE = ROOT / "rust" / "src"

Group = tuple[str, ...]
#: The layers, top first: each a list of groups, each group a tuple of module names (a package
#: name covers its modules).
LAYERS: list[tuple[str, list[Group]]] = [
    ("entry", [("tripedal.__main__",)]),
    ("cli", [("tripedal.cli",)]),
    ("facade", [("tripedal",)]),
    ("presentation", [("tripedal.figures", "tripedal.drawing", "tripedal.export")]),
    ("experiments", [("tripedal.mixed_table", "tripedal.experiments")]),
    ("control | hardware", [("tripedal.control",), ("tripedal.hardware",)]),
    ("selection", [("tripedal.selection",)]),
    ("plant", [("tripedal.plant",)]),
    ("gait_map", [("tripedal.gait_map",)]),
    (
        "on the model",
        [
            (m,)
            for m in (
                "tripedal.gaits",
                "tripedal.command",
                "tripedal.turbulence",
                "tripedal.kinematics",
                "tripedal.plotting",
                "tripedal._schema",
                "tripedal.identify",
            )
        ],
    ),
    ("model", [("tripedal.model",)]),
    ("params", [("tripedal.params",)]),
    ("surface | paths", [("tripedal.surface",), ("tripedal.paths",)]),
    (
        "foundation",
        [
            (
                "tripedal._extensions",
                "tripedal._json",
                "tripedal._validation",
                "tripedal._files",
                "tripedal._futures",
                "tripedal._version",
                "tripedal.exceptions",
                "tripedal.angles",
                "tripedal.pixy",
            )
        ],
    ),
    ("core", [("tripedal._core",)]),
]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    found = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
    found["tripedal._core"] = PACKAGE / "_core.pyi"  # the extension: it imports nothing of the package
    return found


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _target(name: str) -> str:
    """The module an import of ``name`` loads last: ``name`` itself, or the package holding the
    attribute ``name`` names."""
    while name not in MODULES and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


Edge = tuple[str, str, int]  # importer, imported, line


def _walk(tree: ast.AST, type_only: bool) -> list[ast.AST]:
    """The nodes of ``tree`` outside ``if TYPE_CHECKING:`` blocks, or (``type_only``) inside them."""
    out: list[ast.AST] = []

    def visit(node: ast.AST, inside: bool) -> None:
        if inside == type_only:
            out.append(node)
        for child in ast.iter_child_nodes(node):
            guarded = isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING" and child in node.body
            visit(child, inside or guarded)

    visit(tree, False)
    return out


def _imports(name: str, type_only: bool = False) -> list[Edge]:
    """Every import of the package's modules in module ``name``, wherever it is written (with
    ``type_only``: those under ``if TYPE_CHECKING:``, else all the others)."""
    path = MODULES[name]
    if path.suffix != ".py":
        return []
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    base = name.split(".") if _is_package(name) else name.split(".")[:-1]
    out: list[Edge] = []
    for node in _walk(tree, type_only):
        if isinstance(node, ast.Import):
            out += [(name, _target(a.name), node.lineno) for a in node.names if a.name.split(".")[0] == "tripedal"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if node.level - 1 > len(base) - 1:
                    raise AssertionError(f"{path}:{node.lineno}: a relative import above the package")
                anchor = base[: len(base) - (node.level - 1)]
                module = ".".join(anchor + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] != "tripedal":
                continue
            for alias in node.names:
                sub = f"{module}.{alias.name}"
                out.append((name, sub if sub in MODULES else _target(module), node.lineno))
    return [e for e in out if e[1] != name]


def _place(name: str) -> tuple[int, int]:
    """(layer, group) of module ``name``: the entry with the longest name that covers it."""
    best: tuple[int, int, int] = (-1, -1, -1)
    for i, (_, groups) in enumerate(LAYERS):
        for j, group in enumerate(groups):
            for entry in group:
                covers = name == entry or (entry != "tripedal" and name.startswith(entry + "."))
                if covers and len(entry) > best[2]:
                    best = (i, j, len(entry))
    return best[0], best[1]


def _layer_name(name: str) -> str:
    return LAYERS[_place(name)[0]][0]


EDGES = [e for m in sorted(MODULES) for e in _imports(m)]
#: Imports for annotations only (``if TYPE_CHECKING:``): they obey the layers like any other, and
#: may only close a circle inside one package (a protocol whose factories name the classes that
#: implement it, in the modules built on it), where nothing is imported at run time.
TYPE_EDGES = [e for m in sorted(MODULES) for e in _imports(m, type_only=True)]


def _same_package(edge: Edge) -> bool:
    return edge[0].rsplit(".", 1)[0] == edge[1].rsplit(".", 1)[0] and edge[0].count(".") >= 2


def _where(edge: Edge) -> str:
    return f"{edge[0]} -> {edge[1]} ({MODULES[edge[0]].relative_to(ROOT)}:{edge[2]})"


def test_every_module_has_a_layer() -> None:
    unplaced = [m for m in MODULES if _place(m)[0] < 0]
    assert not unplaced, f"modules in no layer of LAYERS (and of the README's module table): {unplaced}"


def test_the_reader_sees_the_imports_it_must() -> None:
    """The reader finds imports in each form the package uses (module level, TYPE_CHECKING,
    inside a function, ``from . import x``, ``from ..x import y``), so that an empty violation
    list means something."""
    pairs = {(a, b) for a, b, _ in EDGES}
    assert ("tripedal.model", "tripedal._core") in pairs  # from . import _core
    assert ("tripedal.model", "tripedal.params") in pairs  # from .params import (...)
    assert ("tripedal.gait_map.maps", "tripedal._validation") in pairs  # from .. import _validation as check
    assert ("tripedal.gait_map.maps", "tripedal.gait_map.io") in pairs  # from .io import ...
    assert ("tripedal.model", "tripedal._core") in pairs
    assert ("tripedal.plotting", "tripedal.model") in pairs  # inside plot_path, and under TYPE_CHECKING
    assert ("tripedal.selection", "tripedal.gait_map") in pairs  # from .gait_map import ... (the package)
    assert ("tripedal.__main__", "tripedal.cli") in pairs
    types = {(a, b) for a, b, _ in TYPE_EDGES}
    assert ("tripedal.control.base", "tripedal.control.pi") in types  # the factories' return types
    assert ("tripedal.control.base", "tripedal.control.pi") not in pairs


def test_imports_go_down_the_layers() -> None:
    violations = []
    for edge in EDGES + TYPE_EDGES:
        (li, gi), (lj, gj) = _place(edge[0]), _place(edge[1])
        if li < lj or (li == lj and gi == gj):
            continue
        how = "the same layer's other group" if li == lj else f"the layer above ({_layer_name(edge[1])!r} over {_layer_name(edge[0])!r})"
        violations.append(f"{_where(edge)}: imports {how}")
    assert not violations, "layer violations:\n" + "\n".join(violations)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_circles() -> None:
    graph: dict[str, set[str]] = defaultdict(set)
    lines: dict[tuple[str, str], Edge] = {}
    for edge in EDGES + [e for e in TYPE_EDGES if not _same_package(e)]:
        graph[edge[0]].add(edge[1])
        lines.setdefault((edge[0], edge[1]), edge)
    circles = _cycles(graph)
    described = [" ; ".join(_where(lines[(a, b)]) for a in component for b in sorted(graph[a]) if b in component) for component in circles]
    assert not circles, "import circles (module level or inside functions):\n" + "\n".join(described)


def test_the_cycle_finder_finds_cycles() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


# --- the Rust crate -------------------------------------------------------------------------------


def _crate_module(path: Path) -> str:
    """The crate's top-level module a source file belongs to (``solver/bdf.rs`` -> ``solver``)."""
    rel = path.relative_to(CRATE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


_CRATE_PATH = re.compile(r"\bcrate::(\{[^}]*\}|[a-z_][a-z0-9_]*)")
_TEST_MODULE = re.compile(r"#\[cfg\(test\)\]\s*(?:pub\s+)?mod\s+\w+\s*\{")
_TEST_MODULE_FILE = re.compile(r"#\[cfg\(test\)\]\s*(?:pub\s+)?mod\s+(\w+)\s*;")


def _test_files() -> set[Path]:
    """The files of ``#[cfg(test)] mod x;`` declarations (``x.rs`` or ``x/mod.rs`` beside the
    declaring module's own folder)."""
    out: set[Path] = set()
    for path in CRATE.rglob("*.rs"):
        folder = path.parent if path.name in ("mod.rs", "lib.rs") else path.with_suffix("")
        for name in _TEST_MODULE_FILE.findall(path.read_text(encoding="utf-8")):
            out |= {folder / f"{name}.rs", folder / name / "mod.rs"}
    return out


def _without_tests(text: str) -> str:
    """Rust source without comments, string and character literals, and ``#[cfg(test)] mod x { ... }``."""
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r'"(?:\\.|[^"\\])*"', '""', text)
    text = re.sub(r"'(?:\\.|[^'\\])'", "' '", text)
    while (match := _TEST_MODULE.search(text)) is not None:
        depth, end = 1, match.end()
        while depth:
            depth += {"{": 1, "}": -1}.get(text[end], 0)
            end += 1
        text = text[: match.start()] + text[end:]
    return text


def _crate_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = defaultdict(set)
    tests = _test_files()
    for path in sorted(CRATE.rglob("*.rs")):
        if path in tests:
            continue
        source = _crate_module(path)
        text = _without_tests(path.read_text(encoding="utf-8"))
        for match in _CRATE_PATH.finditer(text):
            names = match.group(1).strip("{}").split(",") if match.group(1).startswith("{") else [match.group(1)]
            for name in names:
                target = name.strip().split("::")[0]
                if target and target != source and target != "self":
                    graph[source].add(target)
    return graph


def test_the_crate_has_no_module_circles() -> None:
    graph = _crate_graph()
    if not graph:
        pytest.skip("no Rust sources beside the package (an installed copy)")
    assert "params" in graph["dynamics"], "the reader of crate paths finds nothing"
    assert "fixtures" not in graph["simulate"], "the tests inside the modules are read"
    circles = _cycles(graph)
    assert not circles, "module circles in the crate: " + "; ".join(" <-> ".join(c) for c in circles)
