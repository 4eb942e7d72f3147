"""docs/reference.md against the code: every documented parameter, field and entry exists with
the documented default, and nothing of the documented objects is left out (see the page's
second paragraph for its conventions). A failure names the section and what to change."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "reference.md"
#: what the reference must hold (a section each), besides every public object of these modules
MODULES = ("planner.api", "planner.gait")
REQUIRED = (
    "planner.problem.Problem",
    "planner.problem.Problem.phase",
    "planner.problem.Problem.keyframe",
    "planner.problem.Problem.cost",
    "planner.problem.Problem.minimize_time",
    "planner.problem.DEFAULT_WEIGHTS",
    "planner.solution.Solution",
    "robots.robot.Robot",
    "robots.robot.Stance",
    "robots.robot.RobotSource",
    "robots.sources.load",
    "robots.sources.load_for",
)
REQUIRED_DEFAULT = "required"
NO_DEFAULT = "-"


@dataclasses.dataclass
class Table:
    kind: str  # the first header cell: parameter, field, key or attribute
    rows: list[tuple[list[str], str]]  # (names in the first cell, default cell or "")


def sections(page: Path = PAGE) -> dict[str, list[Table]]:
    """``{import path: tables}`` of every ``### `path``` section of ``page``."""
    out: dict[str, list[Table]] = {}
    current: list[Table] | None = None
    header: list[str] | None = None
    for line in page.read_text().splitlines():
        heading = re.fullmatch(r"### `([\w.]+)`", line.strip())
        if heading:
            assert heading.group(1) not in out, f"docs/reference.md: section {heading.group(1)} twice"
            current = out[heading.group(1)] = []
            header = None
        elif line.startswith("#"):
            current, header = None, None
        elif line.startswith("|") and current is not None:
            cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
            if header is None:
                header = cells
                current.append(Table(cells[0], []))
            elif not set("".join(cells)) <= set("-: "):
                default = cells[header.index("default")] if "default" in header else ""
                current[-1].rows.append((re.findall(r"`([^`]+)`", cells[0]), default))
        else:
            header = None
    return out


def resolve(path: str) -> Any:
    parts = path.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for name in parts[cut:]:
            obj = inspect.getattr_static(obj, name) if inspect.isclass(obj) else getattr(obj, name)
        return obj
    raise ModuleNotFoundError(path)


def value_of(cell: str) -> Any:
    text = cell.strip("`")
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return resolve(text)


def instances() -> dict[str, Any]:
    """An object of the documented classes whose attributes are set in ``__init__``."""
    import planner

    return {"planner.problem.Problem": planner.Problem("talos")}


def parameter_errors(where: str, obj: Any, table: Table) -> list[str]:
    function = obj.__func__ if isinstance(obj, (classmethod, staticmethod)) else obj
    signature = inspect.signature(function)
    expected = {}
    for p in signature.parameters.values():
        if p.name in ("self", "cls") and not inspect.isclass(function):
            continue
        star = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "")
        default = NO_DEFAULT if star else REQUIRED_DEFAULT if p.default is p.empty else p.default
        expected[star + p.name] = default
    return compare(where, "parameter", expected, table)


def field_errors(where: str, cls: type, table: Table) -> list[str]:
    expected = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            expected[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            expected[f.name] = f.default_factory()
        else:
            expected[f.name] = REQUIRED_DEFAULT
    return compare(where, "field", expected, table)


def compare(where: str, kind: str, expected: dict[str, Any], table: Table) -> list[str]:
    errors = []
    documented = {}
    for names, cell in table.rows:
        for name in names:
            documented[name] = cell
    for name, default in expected.items():
        shown = repr(default) if isinstance(default, str) and default not in (REQUIRED_DEFAULT, NO_DEFAULT) \
            else str(default)  # fmt: skip
        if name not in documented:
            errors.append(f"{where}: {kind} {name!r} (default {shown}) is not documented: add a row")
            continue
        cell = documented[name]
        if default in (REQUIRED_DEFAULT, NO_DEFAULT) and isinstance(default, str):
            ok = cell == default
        else:
            try:
                ok = cell not in (REQUIRED_DEFAULT, NO_DEFAULT) and _equal(value_of(cell), default)
            except (AttributeError, ModuleNotFoundError):
                ok = False
        if not ok:
            errors.append(f"{where}: {kind} {name!r} is documented with default {cell}, the code has {shown}")
    for name in documented.keys() - expected.keys():
        errors.append(f"{where}: documents {kind} {name!r}, which the code does not have: remove its row")
    return errors


def _equal(a: Any, b: Any) -> bool:
    return type(a) is type(b) and a == b if isinstance(b, (bool, int, float)) else a == b


def members(cls: type) -> set[str]:
    """The public methods and properties defined in ``cls`` itself (not its dataclass fields)."""
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    return {
        name
        for name, value in vars(cls).items()
        if not name.startswith("_") and name not in fields
        and (callable(value) or isinstance(value, (property, classmethod, staticmethod))
             or hasattr(value, "__set_name__"))  # cached_property
    }  # fmt: skip


def errors(page: Path = PAGE) -> list[str]:
    """What ``page`` gets wrong, one sentence each (empty: it matches the code)."""
    found = sections(page)
    out = [f"docs/reference.md: no section ### `{path}`: add one" for path in REQUIRED if path not in found]
    for module in MODULES:
        for name, value in vars(importlib.import_module(module)).items():
            public = not name.startswith("_") and (inspect.isfunction(value) or inspect.isclass(value))
            if public and value.__module__ == module and f"{module}.{name}" not in found:
                out.append(f"docs/reference.md: {module}.{name} has no section ### `{module}.{name}`")
    made = instances()
    for path, tables in found.items():
        where = f"docs/reference.md, {path}"
        try:
            obj = resolve(path)
        except (AttributeError, ModuleNotFoundError):
            out.append(f"{where}: the code has no {path}: rename or remove the section")
            continue
        kinds = [table.kind for table in tables]
        for table in tables:
            if table.kind == "parameter":
                out += parameter_errors(where, obj, table)
            elif table.kind == "field":
                out += field_errors(where, obj, table)
            elif table.kind == "key":
                out += compare(where, "key", dict(obj), table)
            elif table.kind == "attribute":
                for names, _ in table.rows:
                    for name in names:
                        if not (hasattr(obj, name) or hasattr(made.get(path), name)):
                            out.append(f"{where}: documents attribute {name!r}, which the code does not have")
            else:
                out.append(f"{where}: a table headed {table.kind!r} (parameter, field, key or attribute)")
        if inspect.isclass(obj):
            if dataclasses.is_dataclass(obj) and "field" not in kinds:
                out.append(f"{where}: a dataclass needs a table headed 'field'")
            listed = {n for t in tables if t.kind == "attribute" for names, _ in t.rows for n in names}
            for name in sorted(members(obj) - listed):
                if f"{path}.{name}" not in found:
                    out.append(f"{where}: {name!r} is documented nowhere: add a row to its attribute table "
                               f"or a section ### `{path}.{name}`")  # fmt: skip
        elif callable(obj) or isinstance(obj, (classmethod, staticmethod)):
            if "parameter" not in kinds:
                out.append(f"{where}: a function needs a table headed 'parameter' (empty if it has none)")
    return out


def test_the_reference_matches_the_code() -> None:
    found = errors()
    assert not found, "\n".join(found)


def test_the_check_sees_a_missing_parameter_and_a_wrong_default(tmp_path) -> None:
    """A page with a parameter left out and a default changed fails, naming both."""
    text = PAGE.read_text()
    row = text.index("| `duration_guess` |", text.index("### `planner.problem.Problem.phase`"))
    broken = text[:row] + text[text.index("\n", row) + 1 :]
    broken = broken.replace("| `intervals_per_phase` | `20` |", "| `intervals_per_phase` | `8` |")
    page = tmp_path / "reference.md"
    page.write_text(broken)
    found = errors(page)
    assert len(found) == 2, found
    text = "\n".join(found)
    assert "Problem.phase: parameter 'duration_guess' (default None) is not documented" in text
    assert "parameter 'intervals_per_phase' is documented with default `8`, the code has 20" in text


def test_the_page_documents_what_it_claims() -> None:
    """Every section has its tables read: the parser does not skip the page."""
    found = sections()
    assert set(REQUIRED) <= set(found)
    rows = sum(len(table.rows) for tables in found.values() for table in tables)
    assert len(found) >= 40 and rows >= 150, (len(found), rows)
