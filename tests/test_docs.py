"""The code blocks of README.md and docs/*.md run, and the outputs they print are current.

Every ```python block of a page runs, in order, in one fresh interpreter per page (its blocks
share a namespace, as a reader typing them in would), in a temporary working directory. A
```pycon block (``>>>`` prompts and their outputs) runs as a doctest in the same namespace, so
the values it shows are checked. A block preceded by the HTML comment
``<!-- docs-test: compile-only -->`` (a long solve, or an API the page describes ahead of the
code) is compiled, not run, and checked statically: every import resolves, every name it reads
is bound by the page so far, by the block itself or by Python, and every attribute it reads
from a module or a class exists. A block printed between ``<!-- output: COMMAND -->`` and
``<!-- /output -->`` is the output of COMMAND, rewritten by ``scripts/make_docs_outputs.py``.
"""

from __future__ import annotations

import ast
import builtins
import doctest
import importlib
import importlib.util
import inspect
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMPILE_ONLY = "<!-- docs-test: compile-only -->"
FENCE = re.compile(r"^```(\S*)\s*$")
RUN_TIMEOUT_S = 240


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


@dataclass(frozen=True)
class Block:
    page: str
    line: int  # 1-based line of the opening fence
    language: str
    source: str
    compile_only: bool

    @property
    def label(self) -> str:
        return f"{self.page}:{self.line}"


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of a Markdown page, with the marker of the line before each."""
    lines = path.read_text(encoding="utf-8").splitlines()
    found, i, previous = [], 0, ""
    while i < len(lines):
        match = FENCE.match(lines[i])
        if match is None:
            if lines[i].strip():
                previous = lines[i].strip()
            i += 1
            continue
        start, body = i, []
        i += 1
        while i < len(lines) and not lines[i].startswith("```"):
            body.append(lines[i])
            i += 1
        if i == len(lines):
            raise AssertionError(f"{path.name}:{start + 1}: unclosed code fence")
        name = str(path.relative_to(ROOT))
        found.append(Block(name, start + 1, match.group(1), "\n".join(body) + "\n", previous == COMPILE_ONLY))
        previous, i = "", i + 1
    return found


# ---------------------------------------------------------------- static checks (compile-only)


def bound_names(tree: ast.AST) -> set[str]:
    """Names a block binds anywhere (assignments, imports, definitions, arguments, loop targets)."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
            names.add(node.id)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            for alias in node.names:
                names.add(alias.asname or alias.name.split(".")[0])
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
        elif isinstance(node, ast.ExceptHandler) and node.name:
            names.add(node.name)
    return names


def _attribute_chain(node: ast.Attribute) -> tuple[str, list[str]] | None:
    parts: list[str] = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        return node.id, parts[::-1]
    return None


def static_check(block: Block, namespace: dict[str, object]) -> list[str]:
    """What is wrong with a compile-only block (empty when nothing): syntax, imports that do not
    resolve, names read but bound nowhere, attributes of modules and classes that do not exist."""
    try:
        tree = ast.parse(block.source, block.label)
        compile(tree, block.label, "exec")
    except SyntaxError as exc:
        return [f"syntax error: {exc}"]
    problems: list[str] = []
    objects = dict(namespace)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                try:
                    module = importlib.import_module(alias.name)
                except ImportError as exc:
                    problems.append(f"import {alias.name}: {exc}")
                    continue
                top = alias.name.split(".")[0]
                objects[alias.asname or top] = module if alias.asname else sys.modules[top]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            try:
                module = importlib.import_module(node.module)
            except ImportError as exc:
                problems.append(f"from {node.module} import ...: {exc}")
                continue
            for alias in node.names:
                if hasattr(module, alias.name):
                    objects[alias.asname or alias.name] = getattr(module, alias.name)
                elif importlib.util.find_spec(f"{node.module}.{alias.name}") is None:
                    problems.append(f"from {node.module} import {alias.name}: no such name")
    known = bound_names(tree) | set(namespace) | set(dir(builtins))
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load) and node.id not in known:
            problems.append(f"line {node.lineno}: name {node.id!r} is not defined")
        if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Load):
            chain = _attribute_chain(node)
            if chain is None or chain[0] not in objects:
                continue
            target, path = objects[chain[0]], [chain[0]]
            for attr in chain[1]:
                if not (inspect.ismodule(target) or inspect.isclass(target)):
                    break
                if not hasattr(target, attr):
                    spec = inspect.ismodule(target) and importlib.util.find_spec(f"{target.__name__}.{attr}")
                    if not spec:
                        problems.append(f"line {node.lineno}: {'.'.join(path)} has no attribute {attr!r}")
                    break
                target = getattr(target, attr)
                path.append(attr)
    return sorted(set(problems))


# ---------------------------------------------------------------- running a page


def run_page(page: str) -> int:
    """Run one page's blocks in this interpreter (the child process of the test); 0 when all pass."""
    namespace: dict[str, object] = {"__name__": "__docs__"}
    failures = 0
    for block in blocks(ROOT / page):
        if block.language not in ("python", "pycon"):
            continue
        if block.compile_only:
            problems = static_check(block, namespace)
            namespace.update(dict.fromkeys(bound_names(ast.parse(block.source)) - set(namespace)))
            for problem in problems:
                print(f"{block.label} (compile-only): {problem}")
            failures += bool(problems)
            continue
        print(f"{block.label}: running", flush=True)
        if block.language == "python":
            exec(compile(block.source, block.label, "exec"), namespace)
            continue
        test = doctest.DocTestParser().get_doctest(block.source, namespace, block.label, page, block.line)
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
        result = runner.run(test, clear_globs=False)
        namespace.update(test.globs)  # a DocTest runs on a copy of its globals
        failures += bool(result.failed)
    return failures


def test_every_page_has_closed_fences() -> None:
    for path in pages():
        blocks(path)


def test_code_blocks_run(tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT), PLANNER_COMPILE="0", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")  # fmt: skip
    failed = []
    for path in pages():
        page = str(path.relative_to(ROOT))
        if not any(b.language in ("python", "pycon") for b in blocks(path)):
            continue
        cwd = tmp_path / path.stem
        cwd.mkdir()
        run = subprocess.run(
            [sys.executable, __file__, page], cwd=cwd, env=env, capture_output=True, text=True,
            timeout=RUN_TIMEOUT_S,
        )  # fmt: skip
        if run.returncode != 0:
            failed.append(f"--- {page}\n{run.stdout[-4000:]}\n{run.stderr[-4000:]}")
    assert not failed, "\n".join(failed)


def test_static_check_catches_what_it_is_for() -> None:
    """The compile-only pass is not a rubber stamp: it names each kind of mistake."""
    source = (
        "from planner import Environment\n"
        "import robots\n"
        "from planner.environment import Environment as E\n"
        "robots.no_such_loader('talos')\n"
        "E.no_such_scene(2)\n"
        "cone.rows(casadi_wrench)\n"
    )
    problems = static_check(Block("x.md", 1, "python", source, True), {"cone": None})
    text = "\n".join(problems)
    assert "from planner import Environment: no such name" in text
    assert "robots has no attribute 'no_such_loader'" in text
    assert "E has no attribute 'no_such_scene'" in text
    assert "name 'casadi_wrench' is not defined" in text
    assert "'cone'" not in text


def test_printed_outputs_are_current() -> None:
    """Every block marked as a command's output is what the command prints now."""
    script = ROOT / "scripts" / "make_docs_outputs.py"
    spec = importlib.util.spec_from_file_location("make_docs_outputs", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    stale = [f"{page}: {command}" for page, command in module.stale(pages())]
    assert not stale, "stale outputs (run scripts/make_docs_outputs.py): " + ", ".join(stale)


if __name__ == "__main__":
    sys.exit(1 if run_page(sys.argv[1]) else 0)
