"""``planner`` command line, run in-process: stages before Ipopt, true times, bounded solves,
named errors, early output checks, results never lost.

Real solves are few and tiny (talos_sway with 3 knots per phase): one full solve shared by
the module, one stopped by ``--max-iter 2 -q``, one whose output directory disappears during
the solve, and one one-case sweep.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import errno
import inspect
import io
import math
import os
import re
import tempfile
import time
import typing
from pathlib import Path

import pytest

import planner
import problems
from planner import Solution
from planner.cli import build_parser, main
from planner.errors import DiskFullError, OutputError, ProblemError
from planner.files import NAME_MAX, atomic_open, atomic_write, check_writable
from planner.solver import IpoptSolver

PROBLEM = ["talos_sway", "-p", "knots=3"]
STAGES = ("robot loaded", "problem built", "NLP transcribed", "solver created")


def run(argv: list[str]) -> tuple[int, str, str, float]:
    """``main(argv)`` with stdout and stderr captured (CasADi writes Ipopt's output to
    Python's ``sys.stdout``); returns the exit status, both texts and the wall time (s)."""
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue(), time.perf_counter() - start


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> dict:
    path = tmp_path_factory.mktemp("cli") / "sway.npz"
    code, out, err, wall = run(["solve", *PROBLEM, "--out", str(path)])
    return {"code": code, "out": out, "err": err, "wall": wall, "path": path}


@pytest.fixture(scope="module")
def bounded(tmp_path_factory) -> dict:
    path = tmp_path_factory.mktemp("cli") / "bounded.npz"
    code, out, err, wall = run(["solve", *PROBLEM, "--max-iter", "2", "-q", "--out", str(path)])
    return {"code": code, "out": out, "err": err, "path": path}


def line_index(lines: list[str], start: str) -> int:
    return next(i for i, line in enumerate(lines) if line.strip().startswith(start))


# ---------------------------------------------------------------- stages and times
def test_stage_lines_come_in_order_before_ipopt(solved) -> None:
    assert solved["code"] == 0, solved["err"]
    lines = solved["out"].splitlines()
    assert lines[0].startswith("planner solve talos_sway -p knots=3")
    stages = [line_index(lines, stage) for stage in STAGES]
    assert stages == sorted(stages)
    banner = line_index(lines, "This is Ipopt version")
    table = line_index(lines, "iter    objective")
    assert stages[-1] < banner < table
    for i in stages:  # "  NAME   1.23 s  detail"
        assert re.search(r"\s\d+\.\d\d s\s", lines[i]), lines[i]


def test_free_variable_count_is_ipopts(solved) -> None:
    out = solved["out"]
    stated = re.search(r"NLP transcribed .* variables: (\d+) \((\d+) free\), constraints: (\d+)", out)
    ipopt_total = int(re.search(r"Total number of variables\.*:\s+(\d+)", out).group(1))
    stats = Solution.load(solved["path"]).stats
    assert int(stated.group(2)) == ipopt_total == stats["n_free_variables"]
    assert int(stated.group(1)) == stats["n_variables"] > ipopt_total  # the fixed ones are counted too
    assert int(stated.group(3)) == stats["n_constraints"]


def test_summary_times_are_the_saved_stats(solved) -> None:
    stats = Solution.load(solved["path"]).stats
    out = solved["out"]
    summary = re.search(
        r"robot time: (\S+) s \(apart\)  build time: (\S+) s \(transcription (\S+) s \+ solver creation "
        r"(\S+) s\)  solve time: (\S+) s",
        out,
    )
    keys = ("robot_time", "build_time", "transcription_time", "solver_creation_time", "solve_time")
    for key, printed in zip(keys, summary.groups(), strict=True):
        assert printed == f"{stats[key]:.2f}", key
    for stage, key in zip(STAGES, ("robot_time", "problem_time", "transcription_time",
                                   "solver_creation_time"), strict=True):
        assert re.search(rf"{stage}\s+{stats[key]:.2f} s", out), stage
    assert stats["build_time"] == pytest.approx(
        stats["transcription_time"] + stats["solver_creation_time"], rel=1e-12
    )
    # the stages are disjoint intervals of the command's own wall time
    spent = stats["robot_time"] + stats["problem_time"] + stats["build_time"] + stats["solve_time"]
    assert spent <= solved["wall"]
    assert stats["transcription_time"] > stats["problem_time"] > 0


def test_sweep_build_time_is_the_solutions(tmp_path) -> None:
    from planner.sweep import make_spec, read_results, run_sweep

    spec = make_spec("talos_sway", grid=["mu=0.8"], fixed={"knots": 3})
    report = run_sweep(spec, tmp_path / "sweep", workers=1, progress=False)
    assert report.ok
    (row,) = read_results(tmp_path / "sweep")
    stats = Solution.load(tmp_path / "sweep" / row["solution"]).stats
    assert row["build_time"] == pytest.approx(stats["build_time"], rel=1e-9)
    assert row["build_time"] == pytest.approx(
        stats["transcription_time"] + stats["solver_creation_time"], rel=1e-9
    )


# ---------------------------------------------------------------- bounded solves, progress
def test_max_iter_gives_a_failed_result_naming_the_status(bounded) -> None:
    assert bounded["code"] == 1, bounded["err"]
    assert "status: Maximum_Iterations_Exceeded (FAILED)" in bounded["out"]
    assert "solver created" in bounded["out"] and "max_iter 2" in bounded["out"]
    stats = Solution.load(bounded["path"]).stats
    assert stats["status"] == "Maximum_Iterations_Exceeded" and stats["iterations"] == 2
    assert "worst violated constraint: " in bounded["out"]


def test_quiet_progress_replaces_the_table(bounded) -> None:
    out = bounded["out"]
    assert "This is Ipopt version" not in out and "iter    objective" not in out
    # not a terminal: plain lines, the first iteration and (at the end) the last one
    iterations = [int(m) for m in re.findall(r"^  iteration\s+(\d+)", out, flags=re.M)]
    assert iterations[0] == 0 and iterations[-1] == 2
    assert "\r" not in out
    assert line_index(out.splitlines(), "solver created") < line_index(out.splitlines(), "iteration")


def test_time_limit_stops_ipopt(tmp_path) -> None:
    path = tmp_path / "limited.npz"
    code, out, err, _ = run(["solve", *PROBLEM, "--time-limit", "0.001", "-q", "--out", str(path)])
    assert code == 1, err
    assert "max_wall_time 0.001" in out
    assert "status: Maximum_WallTime_Exceeded (FAILED)" in out
    assert Solution.load(path).stats["status"] == "Maximum_WallTime_Exceeded"


def test_the_robot_line_names_the_robot_a_problem_is_asked_to_use(tmp_path) -> None:
    """talos_walk takes ``-p robot=``: the stage line and the saved result name that robot."""
    path = tmp_path / "legs.npz"
    argv = ["solve", "talos_walk", "-p", "robot=talos_legs", "-p", "steps=1", "-p", "knots=2",
            "--max-iter", "1", "-q", "--out", str(path)]  # fmt: skip
    code, out, err, _ = run(argv)
    assert code in (0, 1), err
    robot_line = next(line for line in out.splitlines() if "robot loaded" in line)
    assert "talos_legs: nq 19, nv 18" in robot_line
    assert Solution.load(path).robot == "talos_legs"


def test_a_closed_pipe_ends_quietly() -> None:
    """``planner problems | head -1``: no BrokenPipeError traceback once the reader has gone.

    The reader closes the pipe before the child has printed anything (it is still importing),
    so the child's first write (the listing is 17 kB, past one 8 kB buffer) meets a closed pipe."""
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from planner.cli import main; sys.exit(main(['problems']))"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )
    proc.stdout.close()  # the reader leaves, as `head -1` does after its line
    stderr = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert "Traceback" not in stderr and "BrokenPipeError" not in stderr, stderr


def test_bad_ipopt_option_fails_before_any_stage(tmp_path) -> None:
    code, out, err, _ = run(["solve", *PROBLEM, "-p", "ipopt.no_such_option=3",
                             "--out", str(tmp_path / "x.npz")])
    assert code == 2
    assert err.startswith("planner solve: error: ") and "ipopt.no_such_option" in err
    assert not any(stage in out for stage in STAGES)


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--max-iter", "99999999999999999999"], "ipopt.max_iter"),
        (["-p", "ipopt.max_iter=1e30"], "ipopt.max_iter"),
        (["-p", "ipopt.tol=nan"], "ipopt.tol"),
        (["-p", "ipopt.tol=inf"], "ipopt.tol"),
        (["-p", "ipopt.acceptable_tol=nan"], "ipopt.acceptable_tol"),
    ],
)
def test_ipopt_numbers_out_of_bounds_fail_before_any_stage(tmp_path, argv, option) -> None:
    code, out, err, _ = run(["solve", *PROBLEM, *argv, "--out", str(tmp_path / "x.npz")])
    assert code == 2
    assert err.startswith(f"planner solve: error: {option} must be "), err
    assert not any(stage in out for stage in STAGES)


def test_a_problem_too_large_fails_before_its_transcription(tmp_path) -> None:
    out_file = tmp_path / "x.npz"
    code, out, err, _ = run(["solve", "talos_sway", "-p", "knots=100000", "--out", str(out_file)])
    assert code == 2 and "problem built" in out and "NLP transcribed" not in out
    assert "300,001 points" in err and "more than 100,000" in err and "PLANNER_MAX_VARIABLES=" in err
    assert not out_file.exists()


@pytest.mark.parametrize("argv", [["--max-iter", "0"], ["--max-iter", "2.5"], ["--time-limit", "-1"],
                                  ["--time-limit", "inf"]])
def test_bounds_must_be_positive(argv, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["solve", *PROBLEM, *argv])
    assert exit_.value.code == 2
    assert argv[0] in capsys.readouterr().err


# ---------------------------------------------------------------- help and catalogue
def subparsers() -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_argument_has_help_and_shows_its_default() -> None:
    for name, parser in subparsers().items():
        text = " ".join(parser.format_help().split())
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, (name, action.dest)
            shown = action.option_strings or action.nargs in ("?", "*")
            if shown and not (action.default is None or action.default is False or action.default == []):
                assert f"(default: {action.default})" in text, (name, action.dest)


def test_solve_help_names_its_defaults(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["solve", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: talos_step)" in text
    assert "default: results/PROBLEM.npz" in text
    assert "default: 500" in text  # Ipopt's max_iter in planner.solver.DEFAULT_OPTIONS
    from planner.solver import DEFAULT_OPTIONS

    assert DEFAULT_OPTIONS["max_iter"] == 500


def test_problems_lists_default_unit_and_meaning(capsys) -> None:
    assert main(["problems"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for name in problems.available():
        module = problems.get(name)
        header = line_index(lines, f"{name} (robot ")
        signature = dict(inspect.signature(module.build).parameters)
        hints = typing.get_type_hints(module.build)
        defaults = {key: p.default for key, p in signature.items()}
        documented = problems.parse_parameters(module.__doc__)
        options = defaults.pop("options", None)
        if options is not None:  # a shared options dataclass: its fields are parameters too
            hints |= typing.get_type_hints(type(options))
            defaults |= {f.name: getattr(options, f.name) for f in dataclasses.fields(options)}
            documented = problems.parse_parameters(type(options).__doc__) | documented
        assert set(documented) == set(defaults), name  # every parameter documented, nothing else
        assert list(problems.parameters(name)) == list(defaults), name
        for key, default in defaults.items():
            unit, meaning = documented[key]
            assert unit and meaning, (name, key)
            row = next(line.split() for line in lines[header + 1 :] if line.split()[:1] == [key])
            annotation = hints[key]
            typed = annotation.__name__ if isinstance(annotation, type) else str(annotation)
            expected = f"{typed} {default!r} {unit} "
            assert " ".join(row[1:]).startswith(expected), (name, key, row)


def test_parameter_docstrings_parse() -> None:
    doc = """Title.

    Parameters
    ----------
    a, b : m
        First line
        second line.
    c
        No unit.

    Notes
    -----
    d : s
        Not a parameter.
    """
    assert problems.parse_parameters(doc) == {
        "a": ("m", "First line second line."),
        "b": ("m", "First line second line."),
        "c": ("", "No unit."),
    }


# ---------------------------------------------------------------- -p values
@pytest.mark.parametrize(
    ("problem", "spec", "name", "expected"),
    [
        ("talos_sway", "knots=abc", "knots", "an integer"),
        ("talos_sway", "knots=1e999", "knots", "an integer"),
        ("talos_sway", "knots=[1,2]", "knots", "an integer"),
        ("talos_sway", "knots=None", "knots", "an integer"),
        ("talos_sway", "knots=True", "knots", "an integer"),
        ("talos_sway", "mu=(1,2)", "mu", "a finite number"),
        ("talos_step", "step=abc", "step", "a finite number"),
        ("talos_sway", "sway=nan", "sway", "a finite number"),
        ("talos_sway", "scheme=3", "scheme", "a string"),
        ("paper_single_support", "ellipse=0.1", "ellipse", "a tuple of 2"),
    ],
)
def test_bad_parameter_values_are_named(tmp_path, problem, spec, name, expected) -> None:
    code, out, err, _ = run(["solve", problem, "-p", spec, "--out", str(tmp_path / "x.npz")])
    assert code == 2
    assert err.startswith(f"planner solve: error: parameter {name} of problem '{problem}' must be {expected}")
    assert "NLP transcribed" not in out


def test_bad_parameter_values_are_named_from_python() -> None:
    with pytest.raises(ProblemError) as error:
        problems.build("talos_sway", sway=math.nan)
    assert error.value.name == "sway" and "finite" in str(error.value)
    with pytest.raises(ProblemError) as error:
        problems.build("talos_sway", knots=3.0)
    assert error.value.name == "knots"
    problems.build("talos_sway", knots=3, mu=1)  # an int is a fine float


def test_unknown_problem_and_parameter_are_named(tmp_path) -> None:
    code, _, err, _ = run(["solve", "no_such_problem", "--out", str(tmp_path / "x.npz")])
    assert code == 2 and "unknown problem 'no_such_problem'" in err
    code, _, err, _ = run(["solve", "talos_sway", "-p", "nots=3", "--out", str(tmp_path / "x.npz")])
    assert code == 2 and "unknown parameter(s) nots" in err


@pytest.mark.parametrize("knots", [1, 2, 3, 5])
@pytest.mark.parametrize("name", ["talos_single_support_twist", "talos_step"])
def test_every_knots_value_is_accepted(name, knots) -> None:
    defaults = problems.parameters(name)
    times, _, keyframes = planner.initial_guess(problems.build(name, knots=knots))
    at = [t for t, _ in keyframes]
    if name == "talos_step":  # mid-swing, as documented
        expected = defaults["shift"] + defaults["swing"] / 2
    else:  # a quarter and half of the single-support phase, as documented
        expected = defaults["shift"] + defaults["balance"] / 4
        assert min(abs(t - defaults["shift"] - defaults["balance"] / 2) for t in at) < 1e-9
    assert min(abs(t - expected) for t in at) < 1e-9
    assert len(times) > 2 * knots


# ---------------------------------------------------------------- outputs checked early, never lost
def unwritable_directory(tmp_path: Path) -> Path:
    """A directory in which this process cannot create a file (for root too: /proc)."""
    directory = tmp_path / "read-only"
    directory.mkdir()
    directory.chmod(0o500)
    with contextlib.suppress(OSError):
        probe = directory / "probe"
        probe.write_text("")
        probe.unlink()
        return Path("/proc")  # root: permission bits do not stop it, procfs does
    return directory


def bad_outputs(tmp_path: Path) -> dict[str, Path]:
    (tmp_path / "a-file").write_text("")
    (tmp_path / "a-dir.npz").mkdir()
    return {
        "existing directory": tmp_path / "a-dir.npz",
        "under a file": tmp_path / "a-file" / "deeper" / "x.npz",
        "unwritable": unwritable_directory(tmp_path) / "x.npz",
    }


@pytest.mark.parametrize("case", ["existing directory", "under a file", "unwritable"])
def test_solve_out_is_checked_before_anything(tmp_path, case) -> None:
    path = bad_outputs(tmp_path)[case]
    code, out, err, _ = run(["solve", *PROBLEM, "--out", str(path)])
    assert code == 2
    assert err.startswith(f"planner solve: error: cannot write --out {path}: ")
    assert out == ""  # not even the first line: no stage ran


def test_solve_out_needs_the_npz_suffix(tmp_path) -> None:
    code, out, err, _ = run(["solve", *PROBLEM, "--out", str(tmp_path / "result.txt")])
    assert code == 2 and "--out" in err and ".npz" in err and out == ""


@pytest.mark.parametrize("case", ["existing directory", "under a file", "unwritable"])
def test_other_outputs_are_checked_before_anything(tmp_path, case, monkeypatch) -> None:
    path = bad_outputs(tmp_path)[case]
    result = tmp_path / "result.npz"  # never read: the output is checked first
    monkeypatch.setattr(Solution, "load", lambda *a: pytest.fail("loaded the result before checking"))
    for argv, option in (
        (["view", str(result), "--html", str(path)], "--html"),
        (["preview", *PROBLEM, "--html", str(path)], "--html"),
    ):
        code, out, err, _ = run(argv)
        assert code == 2 and f"cannot write {option} {path}: " in err, (argv, err)
    directory = path if case == "unwritable" else path.parent if case == "under a file" else None
    if directory is not None:
        code, out, err, _ = run(["plot", str(result), "--out", str(directory)])
        assert code == 2 and f"cannot write --out {directory}: " in err
    file_instead = tmp_path / "a-file"
    code, out, err, _ = run(["plot", str(result), "--out", str(file_instead)])
    assert code == 2 and "is an existing file" in err


@pytest.mark.parametrize(
    ("name", "reason"),
    [
        ("a" * 296 + ".npz", "a name in it is 300 bytes long"),
        ("a/" * 2500 + "x.npz", "more than the 4096 a path may have"),
        ("a\0b.npz", "NUL"),
        ("\ud800.npz", "lone surrogate"),
    ],
)
def test_a_path_the_os_cannot_take_is_a_named_error(tmp_path, name, reason) -> None:
    """Too long a name or path, a NUL, a lone surrogate: refused by name before any stage, where
    the OS's own refusal (ENAMETOOLONG, ValueError, UnicodeEncodeError) was a traceback."""
    code, out, err, _ = run(["solve", *PROBLEM, "--out", str(tmp_path / name)])
    assert code == 2 and out == ""
    assert err.startswith("planner solve: error: cannot write --out ") and reason in err, err
    assert "Traceback" not in err


def test_the_longest_file_name_is_written_atomically(tmp_path) -> None:
    """A name of NAME_MAX bytes passes the check and is written: the temporary file beside it
    has a name that fits too."""
    target = tmp_path / ("r" * (NAME_MAX - 4) + ".npz")
    assert check_writable(target, option="--out") == target
    atomic_write(target, b"data")
    assert target.read_bytes() == b"data" and [p.name for p in tmp_path.iterdir()] == [target.name]



def test_a_write_the_disk_cannot_take_is_a_disk_full_error_and_leaves_the_file(tmp_path) -> None:
    target = tmp_path / "kept.npz"
    target.write_bytes(b"before")
    for errno_ in (errno.ENOSPC, errno.EDQUOT):
        with pytest.raises(DiskFullError) as info, atomic_open(target) as f:
            f.write(b"half of it")
            raise OSError(errno_, os.strerror(errno_))
        assert isinstance(info.value, OutputError) and info.value.name == str(target)
        assert f"cannot write {target}: {os.strerror(errno_)} (" in str(info.value)
        assert "free on its file system)" in str(info.value)
    assert target.read_bytes() == b"before" and [p.name for p in tmp_path.iterdir()] == [target.name]

def test_check_writable_accepts_what_can_be_written(tmp_path) -> None:
    assert check_writable(tmp_path / "new" / "deeper" / "x.npz") == tmp_path / "new" / "deeper" / "x.npz"
    assert check_writable(tmp_path, "dir") == tmp_path
    assert check_writable(tmp_path / "new-dir", "dir") == tmp_path / "new-dir"
    assert list(tmp_path.iterdir()) == []  # nothing created, the probe removed
    with pytest.raises(OutputError) as error:
        check_writable(tmp_path, "file", option="--out")
    assert error.value.name == "--out" and error.value.value == str(tmp_path)


def test_a_failed_write_after_the_solve_saves_a_fallback(tmp_path, monkeypatch) -> None:
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    fallback = tmp_path / "fallback"
    fallback.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(fallback))
    solve = IpoptSolver.solve

    def solve_then_break_the_output(self, *args, **kwargs):
        solution = solve(self, *args, **kwargs)
        out_dir.rmdir()
        out_dir.write_text("the output directory became a file during the solve")
        return solution

    monkeypatch.setattr(IpoptSolver, "solve", solve_then_break_the_output)
    # an Ipopt option given as -p ipopt.NAME=V reaches Ipopt: one iteration
    argv = ["solve", *PROBLEM, "-p", "ipopt.max_iter=1", "-q", "--out", str(out_dir / "x.npz")]
    code, out, err, _ = run(argv)
    assert code == 2
    (saved,) = fallback.glob("planner-talos_sway-*.npz")
    assert f"cannot write --out {out_dir / 'x.npz'}" in err and f"the result is saved in {saved}" in err
    stats = Solution.load(saved).stats
    assert stats["status"] == "Maximum_Iterations_Exceeded" and stats["iterations"] == 1



def test_a_full_disk_after_the_solve_saves_a_fallback_and_says_so(tmp_path, monkeypatch) -> None:
    full, fallback = tmp_path / "full", tmp_path / "fallback"
    full.mkdir()
    fallback.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(fallback))
    mkstemp, solve, solved = tempfile.mkstemp, IpoptSolver.solve, []

    def solve_then_fill_the_disk(self, *args, **kwargs):
        solved.append(solve(self, *args, **kwargs))
        return solved[-1]

    def no_space_in_full(*args, dir=None, **kwargs):  # noqa: A002 - mkstemp's name
        if solved and Path(dir) == full:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return mkstemp(*args, dir=dir, **kwargs)

    monkeypatch.setattr(IpoptSolver, "solve", solve_then_fill_the_disk)
    monkeypatch.setattr(tempfile, "mkstemp", no_space_in_full)
    code, out, err, _ = run(["solve", *PROBLEM, "-p", "ipopt.max_iter=1", "-q", "--out", str(full / "x.npz")])
    (saved,) = fallback.glob("planner-talos_sway-*.npz")
    assert code == 2 and "No space left on device" in err and f"the result is saved in {saved}" in err
    assert Solution.load(saved).stats["status"] == "Maximum_Iterations_Exceeded" and not list(full.iterdir())

# ---------------------------------------------------------------- what main() catches
def test_main_does_not_hide_bugs(monkeypatch) -> None:
    def buggy(args):
        raise ValueError("a bug")

    monkeypatch.setattr("planner.cli._cmd_robots", buggy)
    with pytest.raises(ValueError, match="a bug"):
        main(["robots"])


def test_main_names_a_missing_file(tmp_path) -> None:
    code, _, err, _ = run(["verify", str(tmp_path / "missing.npz")])
    assert code == 2 and err.startswith("planner verify: error: ") and "missing.npz" in err


# ---------------------------------------------------------------- a problem script of the user's
SCRIPT = '''"""Talos sways, from a script of the user's.

Parameters
----------
sway : m
    Lateral CoM excursion from the middle.
knots : -
    Collocation intervals per phase.
"""

import problems

ROBOT = "talos"


def build(sway: float = 0.06, knots: int = 3):
    return problems.build("talos_sway", sway=sway, knots=knots)
'''


def write_script(tmp_path: Path, text: str, name: str = "my_sway.py") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def script_solved(tmp_path_factory) -> dict:
    directory = tmp_path_factory.mktemp("script")
    script = write_script(directory, SCRIPT)
    path = directory / "mine.npz"
    code, out, err, _ = run(["solve", str(script), "-q", "--out", str(path)])
    return {"code": code, "out": out, "err": err, "path": path, "script": script}


def test_a_script_gets_the_stages_summary_and_verification(script_solved, solved) -> None:
    assert script_solved["code"] == 0, script_solved["err"]
    out = script_solved["out"]
    lines = out.splitlines()
    assert lines[0] == f"planner solve {script_solved['script']} -> {script_solved['path']}"
    stages = [line_index(lines, stage) for stage in STAGES]
    assert stages == sorted(stages)
    assert "talos: nq 39" in lines[stages[0]]
    for heading in ("status: Solve_Succeeded", "robot time: ", "smallest CWC margin of left_foot",
                    "dynamics: base rows", "saved "):  # fmt: skip
        assert heading in out, heading
    assert "whole-stance stability" not in out  # on request: --stance, or `planner verify`
    assert re.search(r"^  iteration\s+\d+", out, flags=re.M)  # -q: the progress line
    # the same NLP as the catalogue's talos_sway with knots=3: the same motion
    mine, catalogue = Solution.load(script_solved["path"]), Solution.load(solved["path"])
    assert mine.problem == str(script_solved["script"].resolve())
    assert mine.parameters == {"sway": 0.06, "knots": 3}
    assert mine.q.shape == catalogue.q.shape
    assert abs(mine.q - catalogue.q).max() < 1e-6


def test_a_scripts_default_result_is_named_for_its_file(tmp_path, monkeypatch) -> None:
    from planner.pipeline import default_out

    assert default_out(str(tmp_path / "deep" / "my_sway.py")) == Path("results/my_sway.npz")
    assert default_out("talos_sway") == Path("results/talos_sway.npz")


def test_problems_lists_a_scripts_parameters(tmp_path, capsys) -> None:
    script = write_script(tmp_path, SCRIPT)
    assert main(["problems", str(script)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"{script} (robot talos): Talos sways, from a script of the user's."
    rows = {line.split()[0]: line.split() for line in lines[2:] if line.startswith("    ")}
    assert rows["sway"][:4] == ["sway", "float", "0.06", "m"]
    assert rows["knots"][:4] == ["knots", "int", "3", "-"]
    assert " ".join(rows["knots"][4:]) == "Collocation intervals per phase."
    assert [p.name for p in problems.describe(str(script))] == ["sway", "knots"]


@pytest.mark.parametrize(
    ("spec", "expected"),
    [("knots=2.5", "must be an integer"), ("sway=abc", "must be a finite number"),
     ("nots=3", "unknown parameter(s) nots")],
)  # fmt: skip
def test_a_scripts_parameters_are_checked_as_the_catalogues(tmp_path, spec, expected) -> None:
    script = write_script(tmp_path, SCRIPT)
    code, out, err, _ = run(["solve", str(script), "-p", spec, "--out", str(tmp_path / "x.npz")])
    assert code == 2 and err.startswith("planner solve: error: ") and expected in err, err
    assert "NLP transcribed" not in out


def test_a_script_without_robot_is_loaded_by_its_build(tmp_path) -> None:
    """No ROBOT: the robot line comes after the build, which loaded it (and timed it)."""
    script = write_script(tmp_path, SCRIPT.replace('ROBOT = "talos"\n', ""))
    path = tmp_path / "x.npz"
    argv = ["solve", str(script), "-p", "knots=2", "--max-iter", "1", "-q", "--out", str(path)]
    code, out, err, _ = run(argv)
    assert code == 1, err  # one iteration: not solved, but saved
    lines = out.splitlines()
    assert line_index(lines, "problem built") > line_index(lines, "robot loaded")
    assert "(by build()" in lines[line_index(lines, "robot loaded")]
    assert Solution.load(path).parameters["knots"] == 2


BROKEN = {
    "missing file": (None, "No such file or directory"),
    "no build": ("x = 1\n", "has no build(**params) -> Problem function"),
    "syntax error": ("def build(:\n", "failed to load: SyntaxError"),
    "raises on import": ("import no_such_module_here\ndef build():\n    pass\n",
                         "failed to load: ModuleNotFoundError"),
    "build raises": ("def build(knots: int = 3):\n    return 1 / 0\n",
                     "build() of problem script {script} raised ZeroDivisionError: division by zero "
                     "(line 2)"),
    "not a problem": ("def build():\n    return 3\n", "must return a planner.Problem, got int"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BROKEN))
def test_a_broken_script_is_named(tmp_path, case) -> None:
    text, expected = BROKEN[case]
    script = tmp_path / "broken.py"
    if text is not None:
        script.write_text(text)
    code, out, err, _ = run(["solve", str(script), "--out", str(tmp_path / "x.npz")])
    assert code == 2 and "Traceback" not in err, err
    assert err.startswith("planner solve: error: ") and str(script) in err
    assert expected.format(script=script) in err
    assert "NLP transcribed" not in out
    with pytest.raises(ProblemError) as error:
        problems.build(str(script))
    assert error.value.name == "problem"


def test_planner_solve_prints_the_table_one_line_or_nothing() -> None:
    """``planner.solve``: Ipopt's table by default, one progress line with ``progress=True``,
    nothing with ``verbose=False`` (as documented in its docstring)."""
    problem = problems.build("talos_sway", knots=2)
    printed = {}
    for label, flags in (("table", {}), ("progress", {"progress": True}), ("quiet", {"verbose": False})):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            solution = planner.solve(problem, max_iter=2, **flags)
        assert solution.stats["iterations"] == 2
        printed[label] = out.getvalue()
    assert "This is Ipopt version" in printed["table"] and "iter    objective" in printed["table"]
    iterations = [int(m) for m in re.findall(r"^  iteration\s+(\d+)", printed["progress"], flags=re.M)]
    assert iterations[0] == 0 and iterations[-1] == 2 and "This is Ipopt" not in printed["progress"]
    assert printed["quiet"] == ""
