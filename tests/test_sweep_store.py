"""The sweep store: a corrupt manifest or table is a SweepError naming the file and the row,
``--repair`` drops the bad rows (and only them, whose cases run again), ``--out`` is checked
before any case runs, a full disk stops the sweep with the stored cases intact and the unsaved
ones named, and a fuzz test of the reader: mutated files give a valid store or a SweepError,
nothing else.

No solve here: the cases are injected case functions (:func:`stored_case` succeeds and
"saves" a solution file, whose bytes the store writes as it would a real one).
"""

from __future__ import annotations

import csv
import errno
import functools
import io
import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import files
from planner.cli import main
from planner.errors import DiskFullError, SweepError
from planner.sweep import make_spec, noop_case, read_manifest, read_results, run_sweep
from planner.sweep import store as store_module
from planner.sweep.store import OUTCOMES, RESULTS, Store, scan_results

PROBLEM = "talos_sway"
GRID = ["mu=0.4,0.5,0.6,0.7"]


def stored_case(problem: str, params: dict, ipopt: dict) -> dict:
    """A solved case with a solution file (fake bytes: the store does not read them)."""
    return {**noop_case(problem, params, ipopt), "solution": b"not really an npz"}


def counting_case(counter: str, problem: str, params: dict, ipopt: dict) -> dict:
    """:func:`stored_case` that appends the case's mu to ``counter`` (bind with a partial)."""
    with open(counter, "a") as f:
        f.write(f"{params['mu']}\n")
    return stored_case(problem, params, ipopt)


def spec():
    return make_spec(PROBLEM, grid=GRID)


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    """A store of 4 solved cases with their solution files."""
    out = tmp_path_factory.mktemp("good")
    run_sweep(spec(), out, workers=1, case_fn=stored_case, progress=False)
    return out


@pytest.fixture
def store(good: Path, tmp_path: Path) -> Path:
    return shutil.copytree(good, tmp_path / "sweep")


def table(directory: Path) -> list[list[str]]:
    return list(csv.reader(io.StringIO((directory / RESULTS).read_text())))


def write_table(directory: Path, rows: list[list[str]]) -> None:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerows(rows)
    (directory / RESULTS).write_text(buffer.getvalue())


def rerun(directory: Path, tmp_path: Path, **kwargs):
    """Run the same sweep again with a counting case; returns (report, mu of the cases run)."""
    counter = tmp_path / "calls"
    report = run_sweep(spec(), directory, workers=1, progress=False,
                       case_fn=functools.partial(counting_case, str(counter)), **kwargs)  # fmt: skip
    ran = [float(x) for x in counter.read_text().split()] if counter.exists() else []
    return report, sorted(ran)


# ---------------------------------------------------------------- corrupt tables: named, repairable
def garbage(d: Path) -> None:
    (d / RESULTS).write_bytes(b"\x00\xff garbage\nnot,a,table\n")


def truncated(d: Path) -> None:
    text = (d / RESULTS).read_text()
    (d / RESULTS).write_text(text[: len(text) - len(text.splitlines()[-1]) // 2 - 1])  # half the last row


def banana(d: Path) -> None:
    rows = table(d)
    rows[2][rows[0].index("outcome")] = "banana"
    write_table(d, rows)


def duplicated(d: Path) -> None:
    rows = table(d)
    write_table(d, [*rows, rows[3]])


def npz_deleted(d: Path) -> None:
    rows = table(d)
    (d / rows[1][rows[0].index("solution")]).unlink()


@pytest.mark.parametrize(
    ("corrupt", "message", "dropped", "lines"),
    [
        (garbage, r"results.csv line 1: .*: the whole table is unreadable", [0.4, 0.5, 0.6, 0.7], [1]),
        (truncated, r"results.csv line 5 \(case [0-9a-f]{12}\): \d+ fields where the header has", [0.7], [5]),
        (banana, r"results.csv line 3 \(case [0-9a-f]{12}\): outcome 'banana' is not one of", [0.5], [3]),
        (duplicated, r"results.csv line 4 \(case [0-9a-f]{12}\): the case appears on lines 4, 6", [0.6],
         [4, 6]),
        (npz_deleted, r"results.csv line 2 \(case [0-9a-f]{12}\): its solution file .* is missing", [0.4],
         [2]),
    ],
)  # fmt: skip
def test_a_corrupt_table_is_named_and_repair_reruns_only_its_bad_rows(
    store: Path, tmp_path: Path, corrupt, message: str, dropped: list[float], lines: list[int]
) -> None:
    corrupt(store)
    before = (store / RESULTS).read_bytes()
    with pytest.raises(SweepError, match=message) as error:
        rerun(store, tmp_path)
    assert "--repair" in str(error.value) and str(store / RESULTS) in str(error.value)
    assert (store / RESULTS).read_bytes() == before  # refused without touching anything
    with pytest.raises(SweepError, match=message):
        read_results(store)
    report, ran = rerun(store, tmp_path, repair=True)
    assert ran == dropped  # exactly the bad rows' cases ran again
    assert [f"line {line}" in " ".join(report.repaired) for line in lines] == [True] * len(lines)
    assert (store / "results.csv.bak").read_bytes() == before
    rows = read_results(store)
    assert sorted(r["mu"] for r in rows) == [0.4, 0.5, 0.6, 0.7] and report.ok


def test_sweep_plot_names_a_truncated_row(store: Path, capsys) -> None:
    truncated(store)
    assert main(["sweep-plot", str(store), "--metric", "iterations"]) == 2
    err = capsys.readouterr().err
    assert f"{store / RESULTS} line 5" in err and "fields where the header has" in err


def test_cli_repair_names_the_dropped_rows(store: Path, capsys, monkeypatch) -> None:
    banana(store)
    argv = ["sweep", PROBLEM, "--grid", GRID[0], "--out", str(store)]
    assert main(argv) == 2
    assert "outcome 'banana'" in capsys.readouterr().err
    monkeypatch.setattr("planner.sweep.run_sweep", functools.partial(run_sweep, case_fn=stored_case))
    assert main([*argv, "--repair", "--workers", "1"]) == 0
    captured = capsys.readouterr()
    assert f"repaired {store}: dropped results.csv line 3" in captured.err
    assert "outcome 'banana'" in captured.err


# ---------------------------------------------------------------- corrupt manifests and files
@pytest.mark.parametrize(
    ("manifest", "message"),
    [
        ("[]", "holds a JSON list, not a sweep manifest"),
        ('{"format": "cwc-planner-sweep", "format_version": 1, "problem": "talos_sway"}', "field 'specs'"),
        ('{"format": "cwc-planner-sweep", "format_version": 1, "problem": "talos_sway", "specs": [[]]}',
         r"specs\[0\].grid"),
        ('{"format": "cwc-planner-sweep", "format_version": 7, "problem": "talos_sway", "specs": []}',
         "format_version 7"),
        ("{not json", "is not JSON"),
        ("", "is not JSON"),
    ],
)  # fmt: skip
def test_a_corrupt_manifest_is_named_and_repair_rebuilds_it(
    store: Path, tmp_path: Path, manifest: str, message: str
) -> None:
    (store / "manifest.json").write_text(manifest)
    with pytest.raises(SweepError, match=message) as error:
        read_manifest(store)
    assert str(store / "manifest.json") in str(error.value)
    with pytest.raises(SweepError, match=message):
        rerun(store, tmp_path)
    report, ran = rerun(store, tmp_path, repair=True)
    assert ran == [] and "manifest.json rebuilt" in report.repaired[0]  # the rows are kept
    assert read_manifest(store)["specs"][0]["grid"] == {"mu": [0.4, 0.5, 0.6, 0.7]}


def test_a_results_directory_is_refused_even_by_repair(store: Path, tmp_path: Path) -> None:
    (store / RESULTS).unlink()
    (store / RESULTS).mkdir()
    for repair in (False, True):
        with pytest.raises(SweepError, match=r"results.csv is a directory: move it away"):
            rerun(store, tmp_path, repair=repair)
    assert not (tmp_path / "calls").exists()


@pytest.mark.parametrize("where", ["file", "under_file"])
def test_out_must_be_a_writable_directory_before_any_case_runs(tmp_path: Path, where: str, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    out = blocker if where == "file" else blocker / "sweep"
    with pytest.raises(SweepError, match=f"--out {out}") as error:
        rerun(out, tmp_path)
    assert error.value.name == "out" and not (tmp_path / "calls").exists()
    assert main(["sweep", PROBLEM, "--grid", "mu=0.5", "--out", str(out)]) == 2
    assert f"--out {out}" in capsys.readouterr().err


# ---------------------------------------------------------------- full disk
def fill_disk_at(monkeypatch, write: int) -> None:
    """From the store's ``write``-th file write on (1 = the manifest; then each case's solution
    file and table), every write fails as on a full disk: half the data reaches the temporary
    file, then ENOSPC."""
    real, count = files.atomic_write, [0]

    def atomic_write(path, data: bytes) -> None:
        count[0] += 1
        if count[0] < write:
            return real(path, data)
        with files.atomic_open(path, "wb") as f:
            f.write(data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(store_module, "atomic_write", atomic_write)


@pytest.mark.parametrize("write", [6, 7], ids=["solution", "table"])  # of the third case
def test_a_full_disk_stops_the_sweep_naming_the_unsaved_case_and_a_rerun_resumes(
    tmp_path: Path, monkeypatch, write: int
) -> None:
    out = tmp_path / "sweep"
    third = spec().cases()[2]
    with monkeypatch.context() as patch:
        fill_disk_at(patch, write)
        with pytest.raises(DiskFullError) as error:
            run_sweep(spec(), out, workers=1, case_fn=stored_case, progress=False)
    message = str(error.value)
    assert "No space left on device" in message and f"case {third.id} (mu=0.6): solved" in message
    assert "Free space" in message and "run the same command again" in message
    assert [row["mu"] for row in read_results(out)] == [0.4, 0.5]  # intact, and nothing else
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    report, ran = rerun(out, tmp_path)
    assert ran == [0.6, 0.7] and report.ok and len(read_results(out)) == 4


def test_a_full_disk_before_any_case_is_a_named_error_of_the_cli(tmp_path: Path, monkeypatch, capsys) -> None:
    fill_disk_at(monkeypatch, 1)
    out = tmp_path / "sweep"
    assert main(["sweep", PROBLEM, "--grid", "mu=0.5", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "planner sweep: error: cannot write" in err and "No space left on device" in err
    assert "Traceback" not in err and read_results(out) == []


# ---------------------------------------------------------------- fuzz
def _mutations() -> st.SearchStrategy:
    """A list of edits of a file's bytes: replace, insert or delete a span, or truncate."""
    edit = st.tuples(
        st.sampled_from(["replace", "insert", "delete", "truncate", "line"]),
        st.floats(0, 1),
        st.binary(max_size=12)
        | st.sampled_from([b",", b"\n", b'"', b"[", b"{", b"banana", b"solved", b"True", b"nan", b"\xff"]),
    )
    return st.lists(edit, min_size=1, max_size=4)


def _mutate(data: bytes, edits) -> bytes:
    for kind, where, text in edits:
        at = int(where * len(data))
        if kind == "replace":
            data = data[:at] + text + data[at + len(text) :]
        elif kind == "insert":
            data = data[:at] + text + data[at:]
        elif kind == "delete":
            data = data[:at] + data[at + len(text) + 1 :]
        elif kind == "truncate":
            data = data[:at]
        else:  # duplicate or drop a whole line
            lines = data.split(b"\n")
            i = min(int(where * len(lines)), len(lines) - 1)
            lines[i:i] = [lines[i]] if len(text) % 2 else []
            if not len(text) % 2:
                del lines[i]
            data = b"\n".join(lines)
    return data


def test_fuzz_a_mutated_store_is_valid_or_a_sweep_error(good: Path) -> None:
    """Every mutation of results.csv or manifest.json reads as a valid store or raises
    SweepError (nothing else), and ``repair`` turns it into a store that reads cleanly."""
    counts = dict.fromkeys(["valid", "SweepError", "repaired"], 0)

    @settings(max_examples=300, deadline=None, database=None)
    @given(target=st.sampled_from([RESULTS, "manifest.json"]), edits=_mutations())
    def check(target: str, edits) -> None:
        with tempfile.TemporaryDirectory() as tmp:
            directory = shutil.copytree(good, Path(tmp) / "sweep")
            (directory / target).write_bytes(_mutate((directory / target).read_bytes(), edits))
            try:
                read_manifest(directory)
                rows = read_results(directory)
            except SweepError:
                counts["SweepError"] += 1
            else:
                counts["valid"] += 1
                ids = [row["case_id"] for row in rows]
                assert len(set(ids)) == len(ids) and {row["outcome"] for row in rows} <= set(OUTCOMES)
            try:
                store = Store.open(directory, spec(), {}, repair=True)
            except SweepError as exc:  # the one thing repair does not override
                assert "holds a sweep of" in str(exc)
                return
            valid, bad = scan_results(directory)
            assert bad == [] and len(valid) == len(store.rows) <= 4
            assert read_manifest(directory)["problem"] == PROBLEM
            counts["repaired"] += bool(store.repaired)

    check()
    total = counts["valid"] + counts["SweepError"]
    print(f"\nfuzzed stores: {total} ({counts['valid']} valid, {counts['SweepError']} SweepError, "
          f"{counts['repaired']} repaired)")  # fmt: skip
    assert total >= 100 and counts["SweepError"] > 0 and counts["valid"] > 0


def test_a_sweep_of_another_problem_in_the_table_is_refused(store: Path) -> None:
    manifest = json.loads((store / "manifest.json").read_text())
    manifest["problem"] = "talos_step"
    (store / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(SweepError, match="holds a sweep of 'talos_step'"):
        run_sweep(spec(), store, case_fn=noop_case, progress=False)
