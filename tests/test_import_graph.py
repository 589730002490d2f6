"""The package's import graph (every ``import`` statement of hybrid_sim/, also those inside
functions) has no cycles, between modules or between the core's packages, and no back-edges: the
analysis does not import the CLI, and nothing below the nodes (the ROS-free core, the sweep and the
top-level modules) imports ``hybrid_sim.nodes``. Static (ast), no imports are executed;
``tests/test_core_imports.py`` checks that the core imports without rclpy."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "hybrid_sim"
# the layers below the nodes: the core's packages and the package's top-level modules ("" is hybrid_sim itself)
CORE_PACKAGES = ("model", "control", "cycles", "interface", "sim", "bag", "analysis", "optimal", "sweep")
TOP_LEVEL = tuple(sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"))
CORE = (*CORE_PACKAGES, *TOP_LEVEL, "")


def _layer(module: str) -> str:
    """The package (or top-level module) of hybrid_sim a module belongs to: "" for hybrid_sim itself."""
    return module.split(".")[1] if "." in module else ""


def _modules() -> dict[str, Path]:
    mods = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        mods[".".join(parts)] = path
    return mods


def import_graph() -> dict[str, set[str]]:
    """module -> the hybrid_sim modules it imports (``from pkg import name`` counts as pkg.name
    when that is a module, else as pkg; ``from a.b import x`` as a.b, not as the package a)."""
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for module, path in mods.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(parts + ([base] if base else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            else:
                continue
            for target in targets:  # a module that does not exist (yet) is no edge
                if target in mods and target != module:
                    graph[module].add(target)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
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


def test_the_walk_sees_the_package() -> None:
    graph = import_graph()
    assert "hybrid_sim.interface.encoder" in graph["hybrid_sim.nodes.powertrain_node"]
    assert "hybrid_sim.sim.loop" in graph["hybrid_sim.sim.headless"]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycles() -> None:
    assert _cycles(import_graph()) == []


def test_no_cycles_between_the_core_packages() -> None:
    """One package's modules may import another's, or the reverse, not both (e.g. analysis <-> optimal)."""
    packages: dict[str, set[str]] = {layer: set() for layer in CORE}
    for module, targets in import_graph().items():
        if _layer(module) in packages:
            packages[_layer(module)] |= {_layer(t) for t in targets if _layer(t) in packages and _layer(t) != _layer(module)}
    assert _cycles(packages) == []


def test_the_layers_cover_the_package() -> None:
    """Every module is in a core layer, the CLI or the nodes: a new package or top-level module is not unchecked."""
    assert {"jit", "safe_yaml", "isolation"} <= set(TOP_LEVEL)
    assert {_layer(m) for m in import_graph()} - set(CORE) == {"cli", "nodes"}


def test_no_back_edges() -> None:
    back = []
    for module, targets in sorted(import_graph().items()):
        layer = _layer(module)
        for target in sorted(targets):
            if layer == "analysis" and target.startswith("hybrid_sim.cli"):
                back.append(f"{module} -> {target}")
            if layer in CORE and target.startswith("hybrid_sim.nodes"):
                back.append(f"{module} -> {target}")
    assert back == []
