"""The package's layering: no import cycles, no production import of the generator.

The import graph is built here from the source files with :mod:`ast`, independently of the
runner's own graph: every ``import``/``from … import`` statement at any depth (module level,
inside functions, under ``if TYPE_CHECKING``), relative imports resolved, kept when it
names a ``pipeline`` module. ``import a.b`` is an edge to ``a.b``; ``from a import b`` is
an edge to ``a.b`` when that is a module, else to ``a``. The implicit import of a parent
package's ``__init__`` is not an edge.

Checked: (a) no cycle between modules; (b) no cycle between the packages (the
subpackages, and every top-level module as its own node); (c) only ``pipeline.synth``
imports ``pipeline.synth``; (d) the domain core imports nothing of the package but
``pipeline.errors``.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "pipeline"

# Edges known to be wrong, each removed by a named next step; (importer, imported) module
# pairs. test_known_todo_edges_still_exist fails once one of them is gone: then delete it
# here, so the list cannot go stale.
KNOWN_TODO: set[tuple[str, str]] = set()

Graph = dict[str, set[str]]


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Module name → file for every ``.py`` file of the package."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(tree: ast.AST) -> Iterator[ast.Import | ast.ImportFrom]:
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node


def import_graph(files: dict[str, Path]) -> Graph:
    """Module → the package's modules it imports (edges as in the module docstring)."""
    graph: Graph = {}
    for name, path in files.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges: set[str] = set()
        for node in _imports(ast.parse(path.read_bytes(), filename=str(path))):
            if isinstance(node, ast.Import):
                edges.update(a.name for a in node.names if a.name in files)
                continue
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                if sub in files:
                    edges.add(sub)
                elif base in files:
                    edges.add(base)
        edges.discard(name)
        graph[name] = edges
    return graph


def strongly_connected(graph: Graph) -> list[list[str]]:
    """The components of more than one node (Tarjan), each sorted; i.e. the cycles."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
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
    return sorted(found)


def cycle_edges(graph: Graph) -> list[tuple[str, str]]:
    """The edges inside a cycle (both ends in one strongly connected component)."""
    out = []
    for component in strongly_connected(graph):
        members = set(component)
        out += [(a, b) for a in component for b in sorted(graph[a]) if b in members]
    return out


def package_of(module: str) -> str:
    """The layering node of a module: ``pipeline.<sub>`` for a subpackage's modules, the
    module itself for a top-level module (and ``pipeline`` for the package's ``__init__``)."""
    parts = module.split(".")
    if len(parts) >= 2 and (ROOT / parts[1]).is_dir():
        return ".".join(parts[:2])
    return module


def package_graph(graph: Graph) -> Graph:
    """The module graph collapsed to :func:`package_of` nodes (no self-edges)."""
    out: Graph = {}
    for a, targets in graph.items():
        pa = package_of(a)
        out.setdefault(pa, set())
        out[pa].update(package_of(b) for b in targets if package_of(b) != pa)
    return out


def without_known(graph: Graph) -> Graph:
    """The graph without the :data:`KNOWN_TODO` edges."""
    return {a: {b for b in targets if (a, b) not in KNOWN_TODO} for a, targets in graph.items()}


def synth_importers(graph: Graph) -> list[tuple[str, str]]:
    """Edges into ``pipeline.synth`` from modules outside it."""
    return sorted((a, b) for a, targets in graph.items() for b in targets
                  if package_of(b) == "pipeline.synth" and package_of(a) != "pipeline.synth")


def domain_leaks(graph: Graph) -> list[tuple[str, str]]:
    """Edges from ``pipeline.domain`` to any package module but the domain and the errors."""
    return sorted((a, b) for a, targets in graph.items() if package_of(a) == "pipeline.domain"
                  for b in targets if package_of(b) not in ("pipeline.domain", "pipeline.errors"))


@pytest.fixture(scope="module")
def graph() -> Graph:
    return import_graph(module_files())


# --- the graph builder on a package written here ------------------------------------------

def _write(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root / "pipeline"


def test_builder_sees_every_kind_of_import(tmp_path) -> None:
    """Function-level, relative, from-import of a submodule, of a name, ``import a.b``."""
    pkg = _write(tmp_path, {
        "pipeline/__init__.py": "",
        "pipeline/errors.py": "",
        "pipeline/a/__init__.py": "",
        "pipeline/a/x.py": "def f():\n    from pipeline.b import y\n",
        "pipeline/a/z.py": "from . import x\nfrom .x import f\nimport pipeline.errors\n",
        "pipeline/b/__init__.py": "from pipeline.b.y import NAME\n",
        "pipeline/b/y.py": "NAME = 1\nif True:\n    from ..a import x as _x\n",
    })
    got = import_graph(module_files(pkg))
    assert got == {
        "pipeline": set(), "pipeline.errors": set(), "pipeline.a": set(),
        "pipeline.a.x": {"pipeline.b.y"},
        "pipeline.a.z": {"pipeline.a.x", "pipeline.errors"},
        "pipeline.b": {"pipeline.b.y"},
        "pipeline.b.y": {"pipeline.a.x"},
    }
    assert cycle_edges(got) == [("pipeline.a.x", "pipeline.b.y"),
                                ("pipeline.b.y", "pipeline.a.x")]


def test_cycles_found_at_package_level_only_between_packages() -> None:
    """a.p → b.q and b.r → a.s is a package cycle without a module cycle."""
    modules = {"pipeline.a.p": {"pipeline.b.q"}, "pipeline.b.q": set(),
               "pipeline.b.r": {"pipeline.a.s"}, "pipeline.a.s": set()}
    assert strongly_connected(modules) == []
    assert package_of("pipeline.io.bvh") == "pipeline.io"
    assert package_of("pipeline.store") == "pipeline.store"
    collapsed = {"pipeline.a": {"pipeline.b"}, "pipeline.b": {"pipeline.a"}}
    assert strongly_connected(collapsed) == [["pipeline.a", "pipeline.b"]]


# --- the package ---------------------------------------------------------------------------

def test_known_todo_edges_still_exist(graph) -> None:
    """Every allow-listed edge is still in the graph (remove it from the list when fixed)."""
    assert sorted(e for e in KNOWN_TODO if e[1] not in graph.get(e[0], set())) == []


def test_no_module_cycle(graph) -> None:
    assert cycle_edges(without_known(graph)) == []


def test_no_package_cycle(graph) -> None:
    packages = package_graph(without_known(graph))
    assert {"pipeline.io", "pipeline.kinematics", "pipeline.domain", "pipeline.stages",
            "pipeline.evaluation", "pipeline.reports", "pipeline.synth"} <= set(packages)
    assert cycle_edges(packages) == []


def test_only_the_generator_imports_the_generator(graph) -> None:
    """Production code never imports ``pipeline.synth`` (the generator is a test oracle)."""
    assert synth_importers(without_known(graph)) == []


def test_domain_imports_only_errors(graph) -> None:
    assert domain_leaks(graph) == []


def test_synth_and_domain_rules_on_a_small_graph() -> None:
    graph = {"pipeline.synth.a": {"pipeline.synth.b", "pipeline.io.x"},
             "pipeline.synth.b": set(), "pipeline.io.x": set(),
             "pipeline.evaluation.h": {"pipeline.synth.b"},
             "pipeline.domain.laws": {"pipeline.errors", "pipeline.domain.angles",
                                      "pipeline.config"},
             "pipeline.domain.angles": set(), "pipeline.errors": set(), "pipeline.config": set()}
    assert synth_importers(graph) == [("pipeline.evaluation.h", "pipeline.synth.b")]
    assert domain_leaks(graph) == [("pipeline.domain.laws", "pipeline.config")]
