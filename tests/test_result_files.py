"""Result files: every valid file written by ``Solution.save`` loads as it was, every other
file gets a ``ResultFileError`` naming the field, before anything large is inflated.

The base result is synthetic (no solver): Talos in its reference posture with a torso
sway, both feet loaded, the right one lifted in the middle phase, phases consistent with
``t``. A small real solve (talos_sway, 3 knots per phase, Hermite-Simpson) checks that what
the solver writes still loads. The fuzz test mutates the file (bytes, length, metadata
keys and values, array shapes and dtypes) and requires a valid ``Solution`` or a
``ResultFileError``, nothing else.
"""

from __future__ import annotations

import contextlib
import io
import json
import tracemalloc
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import synthetic_solution
from hypothesis import given, settings
from hypothesis import strategies as st

import planner
import problems
import robots
from planner import result_file
from planner.cli import main
from planner.errors import ResultFileError
from planner.solution import Solution

ROBOT = robots.load("talos")
KNOTS = 21
PHASES = [0, 6, 14]


def synthetic(scheme: str = "trapezoidal", full: bool = True, knots: int = KNOTS) -> Solution:
    """The shared synthetic Talos result (tests/conftest.py) with ``knots`` points over 1.5 s."""
    return synthetic_solution(ROBOT, knots, 1.5, scheme=scheme, full=full)


def assert_same(loaded: Solution, saved: Solution) -> None:
    """Every field equal, arrays bit for bit and of the same dtype."""
    for key, value in saved.__dict__.items():
        other = getattr(loaded, key)
        if isinstance(value, np.ndarray):
            assert other.dtype == value.dtype and np.array_equal(other, value), key
        elif key in ("wrenches", "active"):
            assert list(other) == list(value)
            for c in value:
                assert other[c].dtype == value[c].dtype and np.array_equal(other[c], value[c]), (key, c)
        elif key == "stats":
            assert json.dumps(other, sort_keys=True) == json.dumps(value, sort_keys=True)  # NaN == NaN
        elif value is None:
            assert other is None, key
        else:
            assert other == value, key


def archive(solution: Solution, tmp_path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """Arrays and metadata of a saved solution, as stored."""
    with np.load(solution.save(tmp_path / "base.npz")) as data:
        arrays = {key: data[key] for key in data.files}
    return arrays, json.loads(arrays.pop("meta").tobytes())


def write(path: Path, arrays: dict[str, np.ndarray], meta: dict | None) -> Path:
    members = dict(arrays)
    if meta is not None:
        members["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    np.savez_compressed(path, **members)
    return path


@pytest.fixture(scope="module")
def base() -> Solution:
    return synthetic()


@pytest.fixture
def stored(base, tmp_path) -> tuple[dict[str, np.ndarray], dict]:
    return archive(base, tmp_path)


def rejected(path: Path, name: str | None = None, match: str = "") -> ResultFileError:
    with pytest.raises(ResultFileError, match=match) as info:
        Solution.load(path)
    assert "allow_pickle" not in str(info.value)
    if name is not None:
        assert info.value.name == name, (info.value.name, str(info.value))
    return info.value


# --------------------------------------------------------------------------- valid files
@pytest.mark.parametrize(
    ("scheme", "full", "knots"),
    [("trapezoidal", True, KNOTS), ("trapezoidal", False, 20), ("hermite-simpson", True, 21)],
)
def test_saved_files_load_exactly(scheme, full, knots, tmp_path):
    solution = synthetic(scheme, full, knots)
    assert_same(Solution.load(solution.save(tmp_path / "x.npz")), solution)


def test_solver_results_load_exactly(tmp_path):
    """Hermite-Simpson (odd knot count, even phase starts); test_ocp round-trips a trapezoidal solve."""
    solution = planner.solve(problems.build("talos_sway", knots=3, scheme="hermite-simpson"), verbose=False)
    loaded = Solution.load(solution.save(tmp_path / "sway.npz"))
    saved = Solution(
        **{
            **{k: v for k, v in solution.__dict__.items() if k != "solver_state"},  # in memory only
            **json.loads(
                json.dumps(
                    {
                        k: getattr(solution, k)
                        for k in ("stats", "parameters", "keyframes", "footholds", "cones", "true_cones")
                    },
                    default=result_file._json_default,
                )
            ),
        }
    )  # what JSON keeps of the metadata (tuples become lists, numpy scalars floats)
    assert_same(loaded, saved)


def test_integer_and_boolean_like_arrays_load_as_floats_and_booleans(stored, tmp_path):
    arrays, meta = stored
    arrays["t"] = np.arange(KNOTS)  # integer knot times
    arrays["active/left_foot"] = arrays["active/left_foot"].astype(np.uint8)
    meta["phase_durations"] = [
        float(arrays["t"][e] - arrays["t"][s]) for s, e in zip(PHASES, [*PHASES[1:], KNOTS - 1], strict=True)
    ]
    loaded = Solution.load(write(tmp_path / "ints.npz", arrays, meta))
    assert loaded.t.dtype == np.float64 and loaded.t[-1] == KNOTS - 1
    assert loaded.active["left_foot"].dtype == bool and loaded.active["left_foot"].all()


def test_save_refuses_what_load_would_refuse(base, tmp_path):
    """Nothing is written (an older file stays as it was): a saved file always loads."""
    path = base.save(tmp_path / "kept.npz")
    before = path.read_bytes()
    q = base.q.copy()
    q[2, 12] = np.nan
    cases = [
        (Solution(**{**base.__dict__, "q": q}), "q", "must be finite"),
        (Solution(**{**base.__dict__, "robot": "romeo"}), "q", "must have shape"),
        (Solution(**{**base.__dict__, "parameters": {"gain": object()}}), "meta", "cannot store object"),
        (
            Solution(**{**base.__dict__, "footholds": {"left_foot@0": [np.nan, 0.0, 0.0]}}),
            "footholds[left_foot@0]",
            "finite",
        ),
    ]
    for solution, name, match in cases:
        with pytest.raises(ResultFileError, match=match) as info:
            solution.save(path)
        assert info.value.name == name and "cannot write" in str(info.value)
        assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.npz"]  # no temporary file left


# --------------------------------------------------------------------------- not ours
def test_files_that_are_not_results(base, tmp_path):
    text = tmp_path / "notes.npz"
    text.write_text("just some text\n")
    rejected(text, "file", "is not a cwc-planner result: not a readable zip")
    readme = Path(__file__).parents[1] / "README.md"
    rejected(readme, "file", "is not a cwc-planner result")
    whole = base.save(tmp_path / "whole.npz").read_bytes()
    for size in (0, 22, 500, len(whole) // 2, len(whole) - 1):
        (tmp_path / "cut.npz").write_bytes(whole[:size])
        rejected(tmp_path / "cut.npz", match="is not a cwc-planner result")
    np.savez(tmp_path / "foreign.npz", x=np.zeros(3))
    rejected(tmp_path / "foreign.npz", "meta", "not a cwc-planner result: no 'meta' entry")
    np.savez(tmp_path / "pickled.npz", meta=np.array([{"format": "cwc-planner-solution"}], dtype=object))
    rejected(tmp_path / "pickled.npz", "meta", "plain numeric array")


def test_metadata_that_is_not_ours(stored, tmp_path):
    arrays, meta = stored
    cases = [
        ([1, 2], "meta", "not an object"),
        ({**meta, "format": "numpy"}, "format", "not a cwc-planner result: format 'numpy'"),
        ({**meta, "format_version": "1"}, "format_version", "positive integer"),
        ({**meta, "format_version": True}, "format_version", "positive integer"),
        ({**meta, "format_version": 2}, "format_version", "newer cwc-planner"),
        ({k: v for k, v in meta.items() if k != "footholds"}, "footholds", "missing"),
        ({**meta, "colour": "red"}, "colour", "not a metadata field"),
    ]
    for i, (value, name, match) in enumerate(cases):
        path = tmp_path / f"m{i}.npz"
        np.savez(path, **arrays, meta=np.frombuffer(json.dumps(value).encode(), np.uint8))
        rejected(path, name, match)
    np.savez(tmp_path / "bytes.npz", **arrays, meta=np.frombuffer(b"\xff\xfe{", np.uint8))
    rejected(tmp_path / "bytes.npz", "meta", "not JSON")
    np.savez(tmp_path / "floats.npz", **arrays, meta=np.zeros(4))
    rejected(tmp_path / "floats.npz", "meta", "not JSON bytes")


# --------------------------------------------------------------------------- fields
@pytest.mark.parametrize(
    ("field", "value", "name", "match"),
    [
        ("robot", "hrp4", "robot", "catalogued robot"),
        ("robot", 7, "robot", "catalogued robot"),
        ("contacts", ["left_foot", "left_foot"], "contacts", "distinct"),
        ("contacts", ["left_knee"], "contacts", "contacts of talos"),
        ("scheme", "bogus", "scheme", "trapezoidal, hermite-simpson"),
        ("dynamics", "bogus", "dynamics", "centroidal, full"),
        ("phase_knots", [0, 14, 6], "phase_knots", "increase"),
        ("phase_knots", [1, 6, 14], "phase_knots", "increase from 0"),
        ("phase_knots", [0, 6, 20], "phase_knots", "below K - 1"),
        ("phase_knots", [0, 6.0, 14], "phase_knots", "integers"),
        ("phase_durations", [0.45, 0.6], "phase_durations", "one entry per phase"),
        ("phase_durations", [0.45, 0.6, 0.5], "phase_durations[2]", r"t\[20\] - t\[14\]"),
        ("phase_durations", [0.45, 0.6, float("inf")], "phase_durations", "finite"),
        (
            "cones",
            {"left_foot": {"half_length": -0.1, "half_width": 0.05, "mu": 0.4}},
            "cones[left_foot].half_length",
            "positive",
        ),
        (
            "cones",
            {"left_foot": {"half_length": 0.1, "half_width": 0.05, "mu": True}},
            "cones[left_foot].mu",
            "positive",
        ),
        (
            "true_cones",
            {"left_hand": {"half_length": 0.1, "half_width": 0.05, "mu": 0.8}},
            "true_cones[left_hand]",
            "not one of the contacts",
        ),
        (
            "true_cones",
            {"left_foot": {"half_length": 0.1, "half_width": 0.05, "mu": 0.8, "friction": "ice"}},
            "true_cones[left_foot].friction",
            "pyramid, inscribed",
        ),
        ("stats", [], "stats", "JSON object"),
        ("problem", None, "problem", "string"),
        ("versions", {"numpy": 2}, "versions", "version strings"),
        ("footholds", {"left_foot": [0, 0, 0]}, "footholds[left_foot]", "<contact>@"),
        ("footholds", {"left_foot@0": [0, 0]}, "footholds[left_foot@0]", "x, y, yaw"),
        ("footholds", {"left_foot@99": [0, 0, 0]}, "footholds[left_foot@99]", "first knot"),
        ("keyframes", [{"t": 0.5, "point": "k6", "q": []}], "keyframes[0].point", "knot index"),
        ("keyframes", [{"point": 21}], "keyframes[0].point", "knot index"),
        ("keyframes", [{"point": 6, "q": [0.0] * 38}], "keyframes[0].q", "nq = 39"),
        ("keyframes", [{"point": 6, "com": [0, 0, 1]}], "keyframes[0].tolerance", "finite number >= 0"),
        ("keyframes", [{"point": 6, "com": [0, "x", 1], "tolerance": 0}], "keyframes[0].com", "finite"),
        (
            "keyframes",
            [{"point": 6, "frames": {"nose": [0, 0, 1]}, "tolerance": 0}],
            "keyframes[0].frames[nose]",
            "frame of talos",
        ),
        (
            "keyframes",
            [{"point": 6, "posture": {"root_joint": 0}, "tolerance": 0}],
            "keyframes[0].posture[root_joint]",
            "1-DoF joint",
        ),
        ("keyframes", [{"point": 6, "speed": 2}], "keyframes[0].speed", "not a keyframe field"),
    ],
)
def test_bad_metadata_fields_are_named(stored, tmp_path, field, value, name, match):
    arrays, meta = stored
    meta[field] = value
    rejected(write(tmp_path / "bad.npz", arrays, meta), name, match)


def test_a_result_relabelled_as_another_robot_is_named(stored, tmp_path):
    """Alexander's model has other sizes (nq 20): a named shape error, no pinocchio assertion."""
    arrays, meta = stored
    meta["robot"] = "alexander"
    error = rejected(write(tmp_path / "relabelled.npz", arrays, meta), "q", "must have shape")
    assert f"({KNOTS}, {robots.load('alexander').model.nq})" in str(error)


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("t", np.linspace(0, 1, KNOTS)[:, None], "shape"),
        ("t", np.zeros(1), "K >= 2"),
        ("q", np.zeros((KNOTS, 38)), r"shape \(21, 39\)"),
        ("v", np.zeros((KNOTS - 1, 38)), r"shape \(21, 38\)"),
        ("tau", np.zeros((KNOTS, 38)), r"shape \(21, 32\)"),
        ("wrench/left_foot", np.zeros((KNOTS, 5)), r"shape \(21, 6\)"),
        ("active/left_foot", np.ones((KNOTS, 2), bool), r"shape \(21,\)"),
        ("q", np.full((KNOTS, 39), "0.0"), "numeric"),
        ("a", np.zeros((KNOTS, 38), complex), "numeric"),
        ("a", np.zeros((KNOTS, 38), bool), "numeric"),
        ("active/right_foot", np.full(KNOTS, 0.5), "boolean"),
        ("active/right_foot", np.full(KNOTS, 2), "boolean"),
        ("wrench/right_foot", np.zeros((KNOTS, 6), [("x", float)] * 1), "plain numeric"),
    ],
)
def test_bad_arrays_are_named(stored, tmp_path, key, value, match):
    arrays, meta = stored
    arrays[key] = value
    rejected(write(tmp_path / "bad.npz", arrays, meta), key, match)


def test_missing_and_unknown_arrays_are_named(stored, tmp_path):
    arrays, meta = stored
    rejected(
        write(tmp_path / "missing.npz", {k: v for k, v in arrays.items() if k != "v"}, meta), "v", "missing"
    )
    rejected(
        write(tmp_path / "extra.npz", {**arrays, "wrench/left_hand": np.zeros((KNOTS, 6))}, meta),
        "wrench/left_hand",
        "not an array of a result",
    )


@pytest.mark.parametrize(
    ("key", "index", "value"),
    [
        ("q", (3, 10), np.nan),
        ("t", (5,), np.inf),
        ("wrench/left_foot", (2, 2), np.inf),
        ("tau", (0, 0), -np.inf),
    ],
)
def test_non_finite_values_are_named(stored, tmp_path, key, index, value):
    arrays, meta = stored
    arrays[key] = arrays[key].copy()
    arrays[key][index] = value
    error = rejected(write(tmp_path / "bad.npz", arrays, meta), key, "must be finite")
    assert f"entry {index}" in str(error)


def test_reversed_or_empty_time_is_rejected(stored, tmp_path, capsys):
    """A reversed or empty t is refused on load, so neither verify nor simulate gets it (a
    reversed t would replay in MuJoCo as 'flat')."""
    arrays, meta = stored
    reversed_t = {**arrays, "t": arrays["t"][::-1].copy()}
    path = write(tmp_path / "reversed.npz", reversed_t, meta)
    rejected(path, "t", "non-decreasing")
    for command in ("verify", "simulate"):
        assert main([command, str(path)]) == 2
        err = capsys.readouterr().err
        assert "t must be non-decreasing" in err and "Traceback" not in err
    constant = {**arrays, "t": np.zeros(KNOTS)}
    rejected(
        write(tmp_path / "constant.npz", constant, {**meta, "phase_durations": [0.0, 0.0, 0.0]}),
        "t",
        "positive duration",
    )


def test_unit_quaternions_and_hermite_simpson_grids(stored, tmp_path):
    arrays, meta = stored
    q = arrays["q"].copy()
    q[4, 3:7] *= 1.001
    rejected(write(tmp_path / "quat.npz", {**arrays, "q": q}, meta), "q", r"unit quaternions \(knot 4\)")
    even_arrays, even_meta = archive(synthetic("trapezoidal", knots=20), tmp_path)
    even_meta["scheme"] = "hermite-simpson"
    rejected(write(tmp_path / "even.npz", even_arrays, even_meta), "t", "odd number of knots")
    odd = synthetic("hermite-simpson", knots=21)
    odd_arrays, odd_meta = archive(odd, tmp_path)
    odd_meta["phase_knots"] = [0, 7, 14]
    rejected(write(tmp_path / "odd.npz", odd_arrays, odd_meta), "phase_knots", "even with hermite-simpson")


# --------------------------------------------------------------------------- sizes
def _bomb(
    path: Path, arrays: dict[str, np.ndarray], meta: dict, key: str, header_shape: tuple, size: int
) -> Path:
    """A result whose member ``key`` has an .npy header of ``header_shape`` followed by
    ``size`` bytes of zeros, streamed (never in memory) and compressed to almost nothing."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, array in {**arrays, "meta": np.frombuffer(json.dumps(meta).encode(), np.uint8)}.items():
            if name == key:
                continue
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asarray(array))
            zf.writestr(f"{name}.npy", buffer.getvalue())
        with zf.open(f"{key}.npy", "w", force_zip64=True) as f:
            header = io.BytesIO()
            np.lib.format.write_array_header_1_0(
                header, {"descr": "<f8", "fortran_order": False, "shape": header_shape}
            )
            f.write(header.getvalue())
            chunk = bytes(2**20)
            for _ in range(size // len(chunk)):
                f.write(chunk)
            f.write(bytes(size % len(chunk)))
    return path


@pytest.mark.parametrize(
    ("header_shape", "size", "name", "match"),
    [
        ((KNOTS, 6), 300 * 2**20, "file", "at most 268435456 bytes"),  # more than MAX_FILE_BYTES in all
        (
            (KNOTS, 6),
            40 * 2**20,
            "wrench/left_foot",
            r"declares shape \(21, 6\)",
        ),  # more than its header says
        (
            (5_000_000, 6),
            5_000_000 * 48,
            "wrench/left_foot",
            r"must have shape \(21, 6\)",
        ),  # consistent, not K
    ],
)
def test_oversized_members_are_refused_before_inflating(stored, tmp_path, header_shape, size, name, match):
    arrays, meta = stored
    path = _bomb(tmp_path / "bomb.npz", arrays, meta, "wrench/left_foot", header_shape, size)
    assert path.stat().st_size < size / 100  # a small file on disk
    Solution.load(write(tmp_path / "valid.npz", arrays, meta))  # imports and caches outside the count
    tracemalloc.start()
    try:
        rejected(path, name, match)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 5 * 2**20, f"loading used {peak / 2**20:.1f} MiB"


def test_duplicate_members_are_refused(stored, tmp_path):
    arrays, meta = stored
    path = write(tmp_path / "dup.npz", arrays, meta)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # zipfile's "Duplicate name"
        with zipfile.ZipFile(path, "a") as zf:
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, arrays["t"][::-1].copy())
            zf.writestr("t.npy", buffer.getvalue())
    rejected(path, "t.npy", "appears twice")


def test_a_damaged_array_header_is_named(stored, tmp_path):
    """An .npy header whose dict numpy cannot parse (a control byte where a key ends)."""
    arrays, meta = stored
    path = write(tmp_path / "header.npz", arrays, meta)
    with zipfile.ZipFile(path) as zf:
        members = {info.filename: zf.read(info) for info in zf.infolist()}
    members["q.npy"] = members["q.npy"].replace(b"'shape': (", b"'shapm': (").replace(b"), }", b"), \x0e")
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    rejected(path, "q", "is not a cwc-planner result: member 'q' is not a readable array")


# --------------------------------------------------------------------------- fuzz
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 50) | st.floats(allow_nan=True) | st.text(max_size=6),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8,
)
DTYPES = st.sampled_from(["<f8", "<f4", "<i8", "|u1", "|b1", "<c16", "<U3", "|S2", ">f8"])
SHAPES = st.lists(st.integers(0, 45), min_size=0, max_size=3).map(tuple)


@st.composite
def mutations(draw):
    """A list of edits to the stored arrays, the metadata, or the file's bytes."""
    kinds = st.sampled_from(
        [
            "flip",
            "truncate",
            "del_key",
            "add_key",
            "set_key",
            "set_nested",
            "reshape",
            "retype",
            "drop_array",
            "add_array",
            "poke",
        ]
    )
    return draw(
        st.lists(
            st.tuples(kinds, st.integers(0, 2**31 - 1), JSON_VALUES, DTYPES, SHAPES), min_size=1, max_size=3
        )
    )


def apply(edits, arrays: dict[str, np.ndarray], meta: dict, path: Path) -> Path:
    arrays, meta = dict(arrays), json.loads(json.dumps(meta))
    byte_edits = []
    for kind, seed, value, dtype, shape in edits:
        rng = np.random.default_rng(seed)
        keys, names = sorted(meta), sorted(arrays)
        if kind in ("flip", "truncate"):
            byte_edits.append((kind, rng))
        elif kind == "del_key":
            meta.pop(keys[seed % len(keys)], None)
        elif kind == "add_key":
            meta[f"extra{seed % 3}"] = value
        elif kind == "set_key":
            meta[keys[seed % len(keys)]] = value
        elif kind == "set_nested":
            for key in ("cones", "keyframes", "footholds", "phase_knots", "phase_durations"):
                if isinstance(meta.get(key), dict) and meta[key]:
                    inner = sorted(meta[key])[seed % len(meta[key])]
                    if isinstance(meta[key][inner], dict) and meta[key][inner]:
                        meta[key][inner][sorted(meta[key][inner])[seed % len(meta[key][inner])]] = value
                    else:
                        meta[key][inner] = value
                elif isinstance(meta.get(key), list) and meta[key]:
                    i = seed % len(meta[key])
                    if isinstance(meta[key][i], dict) and meta[key][i]:
                        meta[key][i][sorted(meta[key][i])[seed % len(meta[key][i])]] = value
                    else:
                        meta[key][i] = value
        elif kind == "reshape":
            name = names[seed % len(names)]
            arrays[name] = np.resize(arrays[name], shape)
        elif kind == "retype":
            name = names[seed % len(names)]
            with warnings.catch_warnings(), contextlib.suppress(ValueError, TypeError):
                warnings.simplefilter("ignore")
                arrays[name] = arrays[name].astype(dtype)  # unless numpy cannot convert (text to int)
        elif kind == "drop_array":
            arrays.pop(names[seed % len(names)])
        elif kind == "add_array":
            arrays[f"wrench/x{seed % 2}"] = np.zeros(shape)
        elif kind == "poke":
            name = names[seed % len(names)]
            if arrays[name].size:
                arrays[name] = arrays[name].astype(float)
                arrays[name].flat[seed % arrays[name].size] = rng.choice(
                    [np.nan, np.inf, -1e300, 0.0, 2.0, -1.0]
                )
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8))
    data = bytearray(buffer.getvalue())
    for kind, rng in byte_edits:
        if kind == "flip" and data:
            for i in rng.integers(0, len(data), size=int(rng.integers(1, 8))):
                data[i] ^= int(rng.integers(1, 256))
        elif kind == "truncate":
            data = data[: int(rng.integers(0, len(data) + 1))]
    path.write_bytes(bytes(data))
    return path


def test_fuzz_mutated_files_load_or_raise_result_file_error(stored, tmp_path):
    arrays, meta = stored
    tried = {"examples": 0, "loaded": 0, "rejected": 0}

    @settings(max_examples=400, deadline=None)
    @given(edits=mutations())
    def load_mutated(edits):
        path = apply(edits, arrays, meta, tmp_path / "mutated.npz")
        tried["examples"] += 1
        try:
            solution = Solution.load(path)
        except ResultFileError:
            tried["rejected"] += 1
            return
        tried["loaded"] += 1
        K = len(solution.t)
        assert np.all(np.diff(solution.t) >= 0) and solution.duration > 0
        assert solution.q.shape == (K, ROBOT.nq) and np.all(np.isfinite(solution.q))
        for c in solution.contacts:
            assert solution.wrenches[c].shape == (K, 6) and solution.active[c].dtype == bool
        sampled = solution.sample(np.linspace(solution.t[0], solution.t[-1], 3), ROBOT.model)  # used later
        assert np.all(np.isfinite(sampled["q"]))

    load_mutated()
    print(
        f"\nresult-file fuzz: {tried['examples']} mutated files, {tried['loaded']} loaded as valid, "
        f"{tried['rejected']} rejected with ResultFileError"
    )
    assert tried["loaded"] > 0 and tried["rejected"] > 0


def test_bad_files_give_clear_errors(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="no solution file"):
        Solution.load(tmp_path / "missing.npz")
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(ValueError, match="not a cwc-planner result: not a readable"):
        Solution.load(broken)
