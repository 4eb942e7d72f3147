"""A command whose extra is not installed says which extra and the command that installs it,
before any work (the import is made to fail: ``sys.modules[name] = None``)."""

from __future__ import annotations

import contextlib
import io
import shlex
import sys
from pathlib import Path

import pytest
import tomllib

from planner import extras
from planner.cli import main
from planner.errors import MissingExtraError, PlannerError
from planner.solution import Solution

ROOT = Path(__file__).resolve().parents[1]


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def without(monkeypatch, module: str, *packages: str) -> None:
    """Make ``import module`` fail, and forget ``packages`` (and their submodules) so that they
    are imported again."""
    monkeypatch.setitem(sys.modules, module, None)
    for name in list(sys.modules):
        if any(name == p or name.startswith(p + ".") for p in packages):
            monkeypatch.delitem(sys.modules, name)


def test_extras_are_those_of_pyproject() -> None:
    """Every module the table names is a package of that extra in pyproject.toml."""
    optional = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    for extra, modules in extras.EXTRAS.items():
        packages = {requirement.split("==")[0].split("[")[0] for requirement in optional[extra]}
        assert set(modules) <= packages, extra


def test_the_install_command_installs_this_checkouts_extra() -> None:
    words = shlex.split(extras.install_command("sim"))
    assert words[:4] == [sys.executable, "-m", "pip", "install"]
    assert words[4] == "-e"
    root, extra = words[5].removesuffix("]").split("[")
    assert Path(root) == ROOT and extra == "sim"
    project = tomllib.loads((Path(root) / "pyproject.toml").read_text())["project"]
    assert project["name"] == extras.DISTRIBUTION


def test_simulate_without_mujoco_names_the_extra(tmp_path, monkeypatch) -> None:
    without(monkeypatch, "mujoco", "planner.sim")
    monkeypatch.setattr(Solution, "load", lambda *a: pytest.fail("loaded the result before the check"))
    code, out, err = run(["simulate", str(tmp_path / "result.npz")])
    assert code == 2 and out == "" and "Traceback" not in err
    assert err.startswith("planner simulate: error: ")
    assert "extra 'sim'" in err and "not installed: mujoco" in err
    assert extras.install_command("sim") in err


def test_the_simulator_package_needs_its_extra(monkeypatch) -> None:
    without(monkeypatch, "proxsuite", "planner.sim")
    with pytest.raises(MissingExtraError) as error:
        import planner.sim.simulate  # noqa: F401
    assert error.value.name == "sim" and isinstance(error.value, PlannerError)
    assert "not installed: proxsuite" in str(error.value)


def test_a_sweep_on_dask_without_dask_names_the_extra(tmp_path, monkeypatch) -> None:
    without(monkeypatch, "dask")
    out_dir = tmp_path / "sweep"
    code, out, err = run(["sweep", "talos_sway", "--grid", "mu=0.8", "--scheduler", "local:1",
                          "--out", str(out_dir)])  # fmt: skip
    assert code == 2 and "Traceback" not in err
    assert "extra 'sweep'" in err and "not installed: dask" in err and extras.install_command("sweep") in err
    assert not out_dir.exists()  # before any work


def test_a_bad_scheduler_is_named_before_the_extra(monkeypatch) -> None:
    from planner.errors import SweepError
    from planner.sweep.executor import check_scheduler

    without(monkeypatch, "dask")
    with pytest.raises(SweepError):
        check_scheduler("local:0")
    with pytest.raises(MissingExtraError):
        check_scheduler("tcp://127.0.0.1:8786")
    check_scheduler(None)  # the local pool needs no extra


@pytest.mark.parametrize("fmt", ["parquet", "mcap", "rrd"])
def test_an_export_without_its_libraries_names_the_extra(tmp_path, monkeypatch, fmt) -> None:
    without(monkeypatch, "rerun")
    monkeypatch.setattr(Solution, "load", lambda *a: pytest.fail("loaded the result before the check"))
    code, out, err = run(["export", str(tmp_path / "result.npz"), "--format", fmt])
    assert code == 2 and out == "" and "Traceback" not in err
    assert "extra 'export'" in err and "not installed: rerun-sdk" in err
    assert extras.install_command("export") in err and not list(tmp_path.iterdir())


def test_the_plain_exports_need_no_extra(tmp_path, monkeypatch) -> None:
    from conftest import synthetic_solution

    import robots
    from planner.export import FORMATS, export

    for module in ("pyarrow", "foxglove", "rerun"):
        without(monkeypatch, module)
    robot = robots.load("talos")
    solution = synthetic_solution(robot, 11, 1.0)
    for name in ("csv", "json", "joint_trajectory"):
        assert FORMATS[name].extra is None
        export(solution, tmp_path / f"out.{name}", name, 10.0, robot)
        assert (tmp_path / f"out.{name}").stat().st_size > 0
