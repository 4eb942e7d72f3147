"""The import graph follows the declared layers (docs/architecture.md): every import of a
first-party module (at the top of a file, inside a function or under ``TYPE_CHECKING``:
all of them, read with ``ast``) goes to the same layer or a lower one, and the graph of
modules has no cycle."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planner", "robots", "problems")

# bottom to top; a module belongs to the layer of its longest prefix (``planner`` itself, the
# package's __init__, matches only exactly: a new module must be given a layer)
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    (
        "base",
        (
            "planner.errors",
            "planner.checks",
            "planner.files",
            "planner.constants",
            "planner.cache",
            "planner.extras",
        ),
    ),
    (
        "math",
        (
            "planner.wrench",
            "planner.cwc",
            "planner.schemes",
            "planner.symbolic",
            "planner.assembly",
            "planner.c_source",
            "planner.codegen",
            "planner.compiler",
            "planner.kinematics",
            "planner.scenes",
            "planner.environment",
            "planner.wrench_cone",
            "planner.giwc",
        ),
    ),
    ("models", ("planner.contact", "planner.dynamics", "robots")),
    ("data", ("planner.problem", "planner.result_file", "planner.solution")),
    ("problem builders", ("planner.gait",)),
    ("schedule", ("planner.schedule",)),
    ("guess", ("planner.guess",)),
    (
        "nlp",
        (
            "planner.layout",
            "planner.problem_size",
            "planner.clearance",
            "planner.between",
            "planner.swing",
            "planner.residuals",
            "planner.bounds",
            "planner.nlp",
        ),
    ),
    ("solver", ("planner.solver", "planner.stages")),
    (
        "analysis",
        (
            "planner.verification",
            "planner.timescaling",
            "planner.stance_report",
            "planner.viz",
            "planner.sim",
            "planner.sim.simulate",
            "planner.export",
        ),
    ),
    ("catalogue", ("problems", "planner.sweep")),
    (
        "entry points",
        (
            "planner.api",
            "planner.terminal",
            "planner.pipeline",
            "planner.cache_admin",
            "planner.arguments",
            "planner.cli",
            "planner.live",
            "planner",
        ),
    ),
]


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))}


def layer_of(module: str) -> int:
    """Index of a module's layer (the longest matching prefix wins)."""
    best, length = None, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            below = module.startswith(prefix + ".") and prefix != "planner"
            if (module == prefix or below) and len(prefix) > length:
                best, length = index, len(prefix)
    if best is None:
        raise AssertionError(f"{module} is in no layer of tests/test_layers.py: add it there and to the docs")
    return best


def imports(path: Path, known: dict[str, Path]) -> set[str]:
    """First-party modules imported anywhere in a file (``from a import b`` counts ``a.b``
    when that is a module, else ``a``)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in known else node.module
                     for a in node.names]  # fmt: skip
        else:
            continue
        found |= {n for n in names if n.split(".")[0] in PACKAGES}
    return found


def graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports(path, known) - {name} for name, path in known.items()}


def test_every_module_has_a_layer() -> None:
    for name in modules():
        layer_of(name)


def test_no_upward_import() -> None:
    upward = [
        f"{a} ({LAYERS[layer_of(a)][0]}) imports {b} ({LAYERS[layer_of(b)][0]})"
        for a, targets in graph().items()
        for b in sorted(targets)
        if layer_of(b) > layer_of(a)
    ]
    assert not upward, "\n".join(upward)


def test_no_import_cycle() -> None:
    edges = graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state and (cycle := visit(node)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


def test_the_check_sees_lazy_and_type_checking_imports(tmp_path: Path) -> None:
    """The reader counts imports inside functions and under TYPE_CHECKING (a cycle can hide
    in either), and a planted upward edge is reported by layer."""
    source = tmp_path / "planted.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from planner.nlp import NLP\n"
        "def f():\n    import planner.solver\n    from planner import api\n"
    )
    found = imports(source, modules())
    assert found == {"planner.nlp", "planner.solver", "planner.api"}
    assert all(layer_of(m) > layer_of("planner.problem") for m in found)
