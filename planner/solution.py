"""Solution of a planning problem: arrays at the knots, interpolation, files.

A :class:`Solution` holds everything needed to look at, check and replay a
motion without the solver: the knot times ``t`` (s), configurations ``q``
(pinocchio layout), velocities ``v`` and accelerations ``a`` (pinocchio's
tangent space: base linear and angular velocity in the base frame, then joint
rates), joint torques ``tau`` for full dynamics, and one contact wrench per
contact (N, N m; exerted by the ground on the foot, in the sole frame at the
sole centre; zero where the contact is inactive).

Files are ``.npz`` archives with a JSON ``meta`` entry; they are written
atomically (temporary file + rename) and load without CasADi or Ipopt.
"""

from __future__ import annotations

import io
import json
import math
import os
import struct
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import robots
from planner.contact import loaded_points
from planner.environment import Surface, surface_from_record
from planner.errors import ResultFileError, RobotError
from planner.files import atomic_write
from planner.kinematics import QUATERNION_TOLERANCE, foothold_placement, surface_placement, unit_norm_blocks
from planner.schemes import SCHEMES, scheme_named

FORMAT = "cwc-planner-solution"
FORMAT_VERSION = 1


@dataclass
class Solution:
    """A planned motion sampled at its knots.

    Attributes
    ----------
    robot:
        What ``robots.load`` takes: a catalogue name, or the path of a URDF or robot file.
    robot_source:
        For a robot that is not in the catalogue, the record of its files and their SHA-256
        (:meth:`robots.RobotSource.as_dict`; ``robots.load_for(robot, robot_source)`` loads it
        and warns if they changed since); ``None`` for a catalogued robot.
    t:
        Knot times (K,), s, non-decreasing; phase boundaries appear once.
    q, v, a:
        (K, nq), (K, nv), (K, nv) configuration, velocity, acceleration.
    wrenches:
        ``{contact: (K, 6)}`` contact wrenches ``(f, tau)`` in the sole frame, N and N m.
    active:
        ``{contact: (K,) bool}`` whether the contact supports the robot at each knot.
    tau:
        (K, nv - 6) joint torques (full dynamics) or ``None``.
    phase_durations:
        Durations of the phases (s); ``phase_knots`` their first knot index.
    cones:
        ``{contact: {"half_length", "half_width", "mu", "friction"}}`` of the planning
        cones, and ``true_cones`` the same for the physical soles.
    scheme, dynamics:
        Collocation scheme and dynamics model used.
    stats:
        Ipopt outcome: ``status``, ``success``, ``iterations``, ``solve_time``,
        ``objective``, ``primal_infeasibility``, ``dual_infeasibility``,
        ``worst_violation`` (a sentence naming the worst violated constraint).
    problem, parameters, versions:
        Provenance: problem name, its ``build()`` parameters, package versions.
    keyframes:
        Keyframe postures for displays: ``{"t", "point", "q"}`` each.
    footholds:
        ``{"<contact>@<first point>": [x, y, yaw]}`` of every stance (m, rad), in the frame of
        its surface (the ground plane unless ``surfaces`` names another).
    surfaces:
        ``{"<contact>@<first point>": {"name", "rotation" (9, row-major), "translation" (3, m),
        "half_length", "half_width" (m), "mu"}}`` of the stances not on the ground
        (:func:`planner.environment.surface_record`).
    """

    robot: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    wrenches: dict[str, np.ndarray]
    active: dict[str, np.ndarray]
    tau: np.ndarray | None = None
    phase_durations: list[float] = field(default_factory=list)
    phase_knots: list[int] = field(default_factory=list)
    cones: dict[str, dict[str, Any]] = field(default_factory=dict)
    true_cones: dict[str, dict[str, Any]] = field(default_factory=dict)
    scheme: str = "trapezoidal"
    dynamics: str = "centroidal"
    stats: dict[str, Any] = field(default_factory=dict)
    problem: str = ""
    parameters: dict[str, Any] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)
    keyframes: list[dict[str, Any]] = field(default_factory=list)
    footholds: dict[str, list[float]] = field(default_factory=dict)
    surfaces: dict[str, dict[str, Any]] = field(default_factory=dict)
    robot_source: dict[str, Any] | None = None
    #: The solver's final state, for a warm start of a neighbouring problem: ``{"x", "lam_x",
    #: "lam_g"}`` (Ipopt's primal variables and multipliers, in the NLP's own scaling) and
    #: ``"layout"`` (digest of the NLP's variables and rows). In memory only: not saved.
    solver_state: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def success(self) -> bool:
        return bool(self.stats.get("success", False))

    @property
    def duration(self) -> float:
        """Total duration of the motion, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def contacts(self) -> list[str]:
        return list(self.wrenches)

    def loaded(self, contact: str) -> np.ndarray:
        """(K,) bool: ``contact`` carries load at each point (:func:`planner.contact.loaded_points`:
        active there and at both neighbouring points). Where it lifts off or touches down
        (active, but not at a neighbour) the planner fixes its wrench to zero."""
        return loaded_points(self.active[contact])

    def foothold_placement(self, key: str) -> pin.SE3:
        """World placement of the sole of stance ``key`` (``"<contact>@<first point>"``): its
        foothold (x, y, yaw) on the ground, or in the frame of its surface (``surfaces``)."""
        pose = np.asarray(self.footholds[key], float)
        record = self.surfaces.get(key)
        if record is None:
            return foothold_placement(pose)
        return surface_placement(surface_from_record(record), pose)

    def stance_surfaces(self) -> list[Surface]:
        """The surfaces (other than the ground) the stances stand on, each once."""
        records = {record["name"]: record for record in self.surfaces.values()}
        return [surface_from_record(record) for record in records.values()]

    def active_at(self, contact: str, times: np.ndarray) -> np.ndarray:
        """(n,) bool: ``contact`` on the ground at ``times`` (s): at a knot where it is active
        there, between two knots only where it is active at both; held beyond the ends."""
        return active_between(np.asarray(times, float), self.t, self.active[contact])

    # ------------------------------------------------------------------ interpolation
    def sample(self, times: np.ndarray, model: pin.Model) -> dict[str, np.ndarray]:
        """Interpolate ``q, v, a`` and the wrenches at ``times`` (s) with the scheme's interpolant.

        ``model`` is the robot's pinocchio model (``robots.load(solution.robot).model``).
        See :class:`planner.schemes.Trapezoidal` and :class:`planner.schemes.HermiteSimpson`
        for the interpolants. A time on a knot is taken at the start of the interval that
        begins there (the last knot: at the end of the last interval, reconstructed from the
        interval's left end; equal to the stored knot when the defects vanish).
        """
        scheme = scheme_named(self.scheme)
        times = np.atleast_1d(np.asarray(times, float))
        stride = scheme.points_per_interval
        starts = np.arange(0, len(self.t) - 1, stride)
        out = {"q": [], "v": [], "a": []}
        wrenches: dict[str, list] = {c: [] for c in self.contacts}
        for time in times:
            i = int(np.clip(np.searchsorted(self.t[starts], time, side="right") - 1, 0, len(starts) - 1))
            k = starts[i]
            h = self.t[k + stride] - self.t[k]
            s = 0.0 if h <= 0 else float(np.clip((time - self.t[k]) / h, 0.0, 1.0))
            point = scheme.interpolate(self.v, self.a, k, h, s)
            out["q"].append(pin.integrate(model, self.q[k], point.dq))
            out["v"].append(point.v)
            out["a"].append(point.a)
            for c in self.contacts:
                wrenches[c].append(sum(weight * self.wrenches[c][j] for j, weight in point.weights))
        result = {key: np.array(value) for key, value in out.items()}
        result["t"] = times
        result["wrenches"] = {c: np.array(w) for c, w in wrenches.items()}
        return result

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike) -> Path:
        """Write the solution to ``path`` (``.npz``) atomically; returns the path.

        The archive is built in memory and checked as :meth:`load` checks it before anything
        is written, so every file ``save`` writes loads.

        Raises
        ------
        ResultFileError
            If the solution would not load back (a NaN, a shape that does not fit the robot,
            metadata that JSON cannot hold, ...); the file is then not written.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
        arrays = {"t": self.t, "q": self.q, "v": self.v, "a": self.a}
        if self.tau is not None:
            arrays["tau"] = self.tau
        for name in self.contacts:
            arrays[f"wrench/{name}"] = self.wrenches[name]
            arrays[f"active/{name}"] = self.active[name]
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "robot": self.robot,
            "contacts": self.contacts,
            "phase_durations": [float(d) for d in self.phase_durations],
            "phase_knots": [int(k) for k in self.phase_knots],
            "cones": self.cones,
            "true_cones": self.true_cones,
            "scheme": self.scheme,
            "dynamics": self.dynamics,
            "stats": self.stats,
            "problem": self.problem,
            "parameters": self.parameters,
            "versions": self.versions,
            "keyframes": self.keyframes,
            "footholds": self.footholds,
            "surfaces": self.surfaces,
            **({} if self.robot_source is None else {"robot_source": self.robot_source}),
        }
        try:
            text = json.dumps(meta, default=_json_default)
        except (TypeError, ValueError) as exc:  # an object JSON cannot hold, a circular reference
            raise ResultFileError(f"cannot write {path}: {exc}", name="meta", value=None) from exc
        arrays["meta"] = np.frombuffer(text.encode(), np.uint8)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        _ResultFile(f"cannot write {path}", buffer).read()  # raises naming the field
        atomic_write(path, buffer.getvalue())
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Solution:
        """Read a file written by :meth:`save`, checking it against the format first.

        The zip directory is read before any member: members larger than their own
        array header declares, or all together over :data:`MAX_FILE_BYTES` uncompressed
        (:data:`MAX_META_BYTES` for the metadata), are refused before they are inflated.
        Then the metadata (keys, types, a known robot, scheme and dynamics) and the array
        headers (shapes from the knot count K and the robot's nq, nv; numeric dtypes) are
        checked, and last the values (finite, ``t`` non-decreasing over a positive
        duration, unit base quaternions, phases consistent with ``t``).

        Raises
        ------
        FileNotFoundError
            If the file does not exist.
        ResultFileError
            If it is not a cwc-planner result ("not a cwc-planner result: ..."), or a
            field is missing, unknown, of the wrong type, shape or value; ``name`` is
            the field (``"robot"``, ``"q"``, ``"wrench/left_foot"``, ``"keyframes[2].q"``).
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no solution file at {path}")
        return _ResultFile(path).read()


MAX_FILE_BYTES = 256 * 2**20
"""Largest total uncompressed size of a result file's members, bytes."""
MAX_META_BYTES = 4 * 2**20
"""Largest uncompressed size of a result file's JSON metadata, bytes."""
PHASE_TOLERANCE = 1e-6
"""Allowed mismatch (s) between a stored phase duration and the span of its knot times."""
_META_KEYS = (
    "format",
    "format_version",
    "robot",
    "contacts",
    "phase_durations",
    "phase_knots",
    "cones",
    "true_cones",
    "scheme",
    "dynamics",
    "stats",
    "problem",
    "parameters",
    "versions",
    "keyframes",
    "footholds",
)
_CONE_KEYS = ("half_length", "half_width", "mu")
_READ_ERRORS = (
    zipfile.BadZipFile,  # a damaged directory or a CRC mismatch
    zlib.error,  # damaged compressed data
    struct.error,  # a damaged local header
    OSError,
    EOFError,
    ValueError,  # numpy's header parser, zipfile's own checks
    OverflowError,
    NotImplementedError,  # an unsupported compression method
    RuntimeError,  # an encrypted member
)
"""What reading a damaged or foreign archive may raise (the file is then not a result)."""
_KEYFRAME_KEYS = ("t", "point", "q", "com", "frames", "posture", "tolerance")


def _brief(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass
class _Header:
    """An ``.npy`` member's declared array: shape, dtype, order, and where its data starts."""

    info: zipfile.ZipInfo
    shape: tuple[int, ...]
    dtype: np.dtype
    fortran: bool
    offset: int


class _ResultFile:
    """One pass over a result file: the zip directory, the metadata, the headers, the data."""

    def __init__(self, path: Path | str, source: io.BytesIO | None = None) -> None:
        self.path = path  # how messages name the file
        self.source = path if source is None else source  # what is read

    # ------------------------------------------------------------ errors
    def foreign(self, reason: str, name: str = "file") -> ResultFileError:
        return ResultFileError(f"{self.path} is not a cwc-planner result: {reason}", name=name, value=None)

    def bad(self, name: str, requirement: str, value: Any = None) -> ResultFileError:
        got = "" if value is None else f", got {_brief(value)}"
        return ResultFileError(f"{self.path}: {name} {requirement}{got}", name=name, value=value)

    # ------------------------------------------------------------ reading
    def read(self) -> Solution:
        try:
            archive = zipfile.ZipFile(self.source)
        except _READ_ERRORS as exc:
            raise self.foreign(f"not a readable zip/npz archive ({exc})") from exc
        with archive:
            members = self.directory(archive)
            meta = self.meta(archive, members.pop("meta"))
            headers = {key: self.header(archive, key, info) for key, info in members.items()}
            return self.solution(archive, meta, headers)

    def directory(self, archive: zipfile.ZipFile) -> dict[str, zipfile.ZipInfo]:
        """Member name (without ``.npy``) -> zip entry, sizes checked before any inflation."""
        members: dict[str, zipfile.ZipInfo] = {}
        for info in archive.infolist():
            if not info.filename.endswith(".npy"):
                raise self.foreign(f"member {info.filename!r} is not a .npy array", name=info.filename)
            key = info.filename[: -len(".npy")]
            if key in members:
                raise self.foreign(f"member {info.filename!r} appears twice", name=info.filename)
            members[key] = info
        if "meta" not in members:
            raise self.foreign("no 'meta' entry (an .npz file, but not one written by Solution.save)", "meta")
        total = sum(info.file_size for info in members.values())
        if total > MAX_FILE_BYTES:
            raise self.bad(
                "file",
                f"must inflate to at most {MAX_FILE_BYTES} bytes in all (its zip directory declares more)",
                total,
            )
        if members["meta"].file_size > MAX_META_BYTES:
            size = members["meta"].file_size
            raise self.bad(
                "meta",
                f"must inflate to at most {MAX_META_BYTES} bytes (its zip directory declares more)",
                size,
            )
        return members

    def header(self, archive: zipfile.ZipFile, key: str, info: zipfile.ZipInfo) -> _Header:
        """The member's ``.npy`` header; its declared data must fill the member exactly."""
        try:
            with archive.open(info) as f:
                version = np.lib.format.read_magic(f)
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else None
                if version in ((2, 0), (3, 0)):
                    read = np.lib.format.read_array_header_2_0
                if read is None:
                    raise ValueError(f"unknown .npy version {version}")
                shape, fortran, dtype = read(f)
                offset = f.tell()
        except _READ_ERRORS as exc:
            raise self.foreign(f"member {key!r} is not a readable array ({exc})", name=key) from exc
        if dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None:
            raise self.bad(key, "must be a plain numeric array (no objects or records)", str(dtype))
        size = offset + int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if size != info.file_size:
            raise self.foreign(
                f"member {key!r} declares shape {shape} of {dtype} ({size} bytes) but holds "
                f"{info.file_size} bytes",
                name=key,
            )
        return _Header(info, tuple(shape), dtype, fortran, offset)

    def data(self, archive: zipfile.ZipFile, key: str, header: _Header) -> np.ndarray:
        """The member's values (its header already checked)."""
        try:
            with archive.open(header.info) as f:
                f.seek(header.offset)
                raw = bytearray(f.read(header.info.file_size - header.offset))
                if f.read(1):
                    raise ValueError("data past the declared size")
        except _READ_ERRORS as exc:
            raise self.foreign(f"member {key!r} is corrupt ({exc})", name=key) from exc
        if len(raw) != header.info.file_size - header.offset:
            raise self.foreign(f"member {key!r} is truncated", name=key)
        array = np.frombuffer(raw, dtype=header.dtype)
        return array.reshape(header.shape, order="F" if header.fortran else "C")

    def meta(self, archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> dict[str, Any]:
        header = self.header(archive, "meta", info)
        if header.dtype != np.uint8 or len(header.shape) != 1:
            raise self.foreign(f"'meta' is a {header.shape} array of {header.dtype}, not JSON bytes", "meta")
        try:
            meta = json.loads(self.data(archive, "meta", header).tobytes().decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
            raise self.foreign(f"'meta' is not JSON ({exc})", "meta") from exc
        if not isinstance(meta, dict):
            raise self.foreign(f"'meta' is a JSON {type(meta).__name__}, not an object", "meta")
        if meta.get("format") != FORMAT:
            raise self.foreign(f"format {_brief(meta.get('format'))}, expected {FORMAT!r}", "format")
        version = meta.get("format_version")
        if not _is_int(version) or version < 1:
            raise self.bad("format_version", "must be a positive integer", version)
        if version > FORMAT_VERSION:
            raise self.bad(
                "format_version",
                f"is {version}: written by a newer cwc-planner (this one reads up to {FORMAT_VERSION})",
            )
        missing = [key for key in _META_KEYS if key not in meta]
        if missing:
            raise self.bad(missing[0], f"is missing from the metadata (missing: {', '.join(missing)})")
        unknown = sorted(set(meta) - set(_META_KEYS) - {"surfaces", "robot_source"})  # optional
        if unknown:
            raise self.bad(unknown[0], f"is not a metadata field of format {FORMAT_VERSION}", unknown)
        return meta

    # ------------------------------------------------------------ checking
    def solution(
        self, archive: zipfile.ZipFile, meta: dict[str, Any], headers: dict[str, _Header]
    ) -> Solution:
        from planner.cwc import FRICTION_MODELS
        from planner.dynamics import DYNAMICS

        name = meta["robot"]
        try:
            robot = robots.load_for(name, meta.get("robot_source"))
        except RobotError as error:
            key = "robot_source" if error.name == "robot_source" else "robot"
            raise self.bad(key, f"must be a catalogued robot or a robot path ({error})", name) from None
        model = robot.model
        contacts = meta["contacts"]
        if (
            not isinstance(contacts, list)
            or not all(isinstance(c, str) and c in robot.contacts for c in contacts)
            or len(set(contacts)) != len(contacts)
        ):
            raise self.bad(
                "contacts", f"must list distinct contacts of {name} ({', '.join(robot.contacts)})", contacts
            )
        for key, known in (("scheme", SCHEMES), ("dynamics", DYNAMICS)):
            if not isinstance(meta[key], str) or meta[key] not in known:
                raise self.bad(key, f"must be one of {', '.join(known)}", meta[key])

        expected = {"t", "q", "v", "a"} | {f"{kind}/{c}" for c in contacts for kind in ("wrench", "active")}
        missing = sorted(expected - set(headers))
        if missing:
            raise self.bad(missing[0], f"is missing from the arrays (missing: {', '.join(missing)})")
        unknown = sorted(set(headers) - expected - {"tau"})
        if unknown:
            raise self.bad(unknown[0], f"is not an array of a result (contacts lists {contacts})", unknown)
        if len(headers["t"].shape) != 1 or headers["t"].shape[0] < 2:
            raise self.bad("t", "must have shape (K,) with K >= 2 knots", headers["t"].shape)
        K = headers["t"].shape[0]
        widths = {"q": model.nq, "v": model.nv, "a": model.nv, "tau": model.nv - 6}
        widths.update({f"wrench/{c}": 6 for c in contacts})
        for key, header in headers.items():
            shape = (K, widths[key]) if key in widths else (K,)
            if header.shape != shape:
                raise self.bad(key, f"must have shape {shape} (K = {K} knots, robot {name})", header.shape)
            active = key.startswith("active/")
            if header.dtype.kind not in ("biu" if active else "fiu"):
                requirement = "must be boolean (or integers 0 and 1)" if active else "must be numeric"
                raise self.bad(key, requirement, str(header.dtype))

        arrays = {key: self.data(archive, key, header) for key, header in headers.items()}
        for key, array in arrays.items():
            if key.startswith("active/"):
                if array.dtype.kind != "b" and not np.all((array == 0) | (array == 1)):
                    raise self.bad(key, "must be boolean (or integers 0 and 1)", str(array.dtype))
                arrays[key] = array.astype(bool)
            else:
                if not np.all(np.isfinite(array)):
                    bad = np.argwhere(~np.isfinite(array))[0]
                    raise self.bad(
                        key, f"must be finite (entry {tuple(int(i) for i in bad)})", array[tuple(bad)]
                    )
                arrays[key] = array.astype(float, copy=False)
        t = arrays["t"]
        if np.any(np.diff(t) < 0):
            k = int(np.argmax(np.diff(t) < 0))
            raise self.bad(
                "t", f"must be non-decreasing (t[{k + 1}] < t[{k}])", [float(t[k]), float(t[k + 1])]
            )
        if not t[-1] > t[0]:
            raise self.bad("t", "must span a positive duration", float(t[-1] - t[0]))
        scheme = SCHEMES[meta["scheme"]]
        if (K - 1) % scheme.points_per_interval:
            raise self.bad(
                "t", f"must have an odd number of knots with {scheme} (intervals + midpoints)", K
            )
        norms = np.concatenate(
            [np.linalg.norm(arrays["q"][:, s], axis=1)[:, None] for s in unit_norm_blocks(model)], 1
        )
        if norms.size and np.any(np.abs(norms - 1) > QUATERNION_TOLERANCE):
            k = int(np.argwhere(np.abs(norms - 1) > QUATERNION_TOLERANCE)[0, 0])
            raise self.bad("q", f"must hold unit quaternions (knot {k})", float(norms[k].max()))

        self.phases(meta, t)
        for key in ("cones", "true_cones"):
            self.cones(key, meta[key], contacts, FRICTION_MODELS)
        for key in ("stats", "parameters", "versions", "footholds"):
            if not isinstance(meta[key], dict):
                raise self.bad(key, "must be a JSON object", meta[key])
        if not isinstance(meta["problem"], str):
            raise self.bad("problem", "must be a string", meta["problem"])
        if not all(isinstance(v, str) for v in meta["versions"].values()):
            raise self.bad("versions", "must map packages to version strings", meta["versions"])
        self.footholds(meta["footholds"], contacts, K)
        surfaces = meta.get("surfaces", {})
        self.surfaces(surfaces, meta["footholds"])
        self.keyframes(meta["keyframes"], robot, K)
        return Solution(
            robot=name,
            t=t,
            q=arrays["q"],
            v=arrays["v"],
            a=arrays["a"],
            tau=arrays.get("tau"),
            wrenches={c: arrays[f"wrench/{c}"] for c in contacts},
            active={c: arrays[f"active/{c}"] for c in contacts},
            **{key: meta[key] for key in _META_KEYS[4:] if key != "robot"},
            surfaces=surfaces,
            robot_source=meta.get("robot_source"),
        )

    def phases(self, meta: dict[str, Any], t: np.ndarray) -> None:
        knots, durations = meta["phase_knots"], meta["phase_durations"]
        K = len(t)
        if not isinstance(knots, list) or not all(_is_int(k) for k in knots):
            raise self.bad("phase_knots", "must be a list of integers", knots)
        if knots and (
            knots[0] != 0 or any(b <= a for a, b in zip(knots, knots[1:], strict=False)) or knots[-1] >= K - 1
        ):
            raise self.bad("phase_knots", f"must increase from 0 and stay below K - 1 = {K - 1}", knots)
        if any(k % SCHEMES[meta["scheme"]].points_per_interval for k in knots):
            raise self.bad(
                "phase_knots", f"must be even with {meta['scheme']} (a phase starts on an interval)", knots
            )
        if not isinstance(durations, list) or not all(_is_number(d) and math.isfinite(d) for d in durations):
            raise self.bad("phase_durations", "must be a list of finite numbers (s)", durations)
        if len(durations) != len(knots):
            raise self.bad("phase_durations", f"must have one entry per phase ({len(knots)})", durations)
        ends = [*knots[1:], K - 1]
        for p, (first, last, duration) in enumerate(zip(knots, ends, durations, strict=True)):
            span = float(t[last] - t[first])
            if abs(span - duration) > PHASE_TOLERANCE:
                raise self.bad(
                    f"phase_durations[{p}]", f"must equal t[{last}] - t[{first}] = {span:.9g} s", duration
                )

    def cones(self, key: str, cones: Any, contacts: list[str], frictions: tuple[str, ...]) -> None:
        if not isinstance(cones, dict):
            raise self.bad(key, "must be a JSON object {contact: cone}", cones)
        for contact, cone in cones.items():
            field_name = f"{key}[{contact}]"
            if contact not in contacts:
                raise self.bad(field_name, f"is not one of the contacts {contacts}", contact)
            if not isinstance(cone, dict):
                raise self.bad(
                    field_name, "must be an object {half_length, half_width, mu[, friction]}", cone
                )
            unknown = sorted(set(cone) - {*_CONE_KEYS, "friction"})
            if unknown:
                raise self.bad(f"{field_name}.{unknown[0]}", "is not a cone parameter", unknown)
            for size in _CONE_KEYS:
                value = cone.get(size)
                if not _is_number(value) or not math.isfinite(value) or value <= 0:
                    raise self.bad(f"{field_name}.{size}", "must be a positive finite number", value)
            if "friction" in cone and cone["friction"] not in frictions:
                raise self.bad(
                    f"{field_name}.friction", f"must be one of {', '.join(frictions)}", cone["friction"]
                )

    def footholds(self, footholds: dict[str, Any], contacts: list[str], K: int) -> None:
        for key, value in footholds.items():
            contact, _, first = key.rpartition("@")
            if contact not in contacts or not first.isdigit() or int(first) >= K:
                raise self.bad(f"footholds[{key}]", f"must be named '<contact>@<first knot < {K}>'", key)
            if not _finite_list(value, 3):
                raise self.bad(f"footholds[{key}]", "must be [x, y, yaw] (m, rad), finite", value)

    def surfaces(self, surfaces: Any, footholds: dict[str, Any]) -> None:
        if not isinstance(surfaces, dict):
            raise self.bad("surfaces", "must be a JSON object", surfaces)
        for key, value in surfaces.items():
            if key not in footholds:
                raise self.bad(f"surfaces[{key}]", "must name a stance of footholds", key)
            if (
                not isinstance(value, dict)
                or not isinstance(value.get("name"), str)
                or not _finite_list(value.get("rotation"), 9)
                or not _finite_list(value.get("translation"), 3)
                or not all(_is_number(value.get(k)) for k in ("half_length", "half_width", "mu"))
            ):
                raise self.bad(
                    f"surfaces[{key}]",
                    "must be {name, rotation (9), translation (3), half_length, half_width, mu}, finite",
                    value,
                )

    def keyframes(self, keyframes: Any, robot: Any, K: int) -> None:
        model = robot.model
        if not isinstance(keyframes, list):
            raise self.bad("keyframes", "must be a list", keyframes)
        for i, kf in enumerate(keyframes):
            where = f"keyframes[{i}]"
            if not isinstance(kf, dict):
                raise self.bad(where, "must be a JSON object", kf)
            unknown = sorted(set(kf) - set(_KEYFRAME_KEYS))
            if unknown:
                raise self.bad(f"{where}.{unknown[0]}", "is not a keyframe field", unknown)
            if not _is_int(kf.get("point")) or not 0 <= kf["point"] < K:
                raise self.bad(f"{where}.point", f"must be a knot index in [0, {K})", kf.get("point"))
            if "t" in kf and not (_is_number(kf["t"]) and math.isfinite(kf["t"])):
                raise self.bad(f"{where}.t", "must be a finite time (s)", kf["t"])
            if "q" in kf and not _finite_list(kf["q"], model.nq):
                raise self.bad(
                    f"{where}.q", f"must be a configuration of nq = {model.nq} finite numbers", kf["q"]
                )
            targets = kf.get("com") is not None or kf.get("frames") or kf.get("posture")
            tolerance = kf.get("tolerance", 0.0)
            if (targets and "tolerance" not in kf) or not (
                _is_number(tolerance) and math.isfinite(tolerance) and tolerance >= 0
            ):
                raise self.bad(f"{where}.tolerance", "must be a finite number >= 0 (m or rad)", tolerance)
            if kf.get("com") is not None and not _finite_list(kf["com"], 3, free=True):
                raise self.bad(f"{where}.com", "must be 3 finite numbers or null (m)", kf["com"])
            frames = kf.get("frames", {})
            if not isinstance(frames, dict):
                raise self.bad(f"{where}.frames", "must be an object {frame: [x, y, z]}", frames)
            for frame, target in frames.items():
                if not model.existFrame(frame) or not _finite_list(target, 3, free=True):
                    raise self.bad(
                        f"{where}.frames[{frame}]",
                        f"must be a frame of {robot.name} at 3 finite numbers or null (m)",
                        target,
                    )
            posture = kf.get("posture", {})
            if not isinstance(posture, dict):
                raise self.bad(f"{where}.posture", "must be an object {joint: position}", posture)
            for joint, value in posture.items():
                known = model.existJointName(joint) and model.nqs[model.getJointId(joint)] == 1
                if not known or not (_is_number(value) and math.isfinite(value)):
                    raise self.bad(
                        f"{where}.posture[{joint}]",
                        f"must be a 1-DoF joint of {robot.name} at a finite position",
                        value,
                    )


def _finite_list(value: Any, size: int, free: bool = False) -> bool:
    """``value`` is a list of ``size`` finite numbers (``None`` allowed when ``free``)."""
    return (
        isinstance(value, list)
        and len(value) == size
        and all((free and x is None) or (_is_number(x) and math.isfinite(x)) for x in value)
    )


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot store {type(obj).__name__} in solution metadata")


def active_between(times: np.ndarray, t: np.ndarray, active: np.ndarray) -> np.ndarray:
    """(n,) ``active`` (given at the increasing times ``t``, s) at ``times``: between two of
    ``t`` only when it holds at both; held beyond the ends."""
    return np.interp(times, t, np.asarray(active, dtype=float)) == 1.0
