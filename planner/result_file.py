"""The result file format: a :class:`~planner.solution.Solution` as an ``.npz`` archive.

An archive holds one ``.npy`` member per array, ``t``, ``q``, ``v``, ``a``, ``tau`` (full
dynamics only), ``wrench/<contact>`` and ``active/<contact>``, and a ``meta`` member: the
UTF-8 bytes of a JSON object with the format name and version and the other fields
(:data:`META_KEYS`, and ``surfaces`` when a stance is off the ground).

:func:`encode` builds the archive of a solution's fields in memory and checks it as
:func:`read` does; :func:`read` checks a file in one pass, cheapest first: the zip directory
(sizes, before any member is inflated), the metadata (keys, types, a known robot, scheme and
dynamics), the array headers (shapes from the knot count K and the robot's nq, nv; numeric
dtypes), then the values (finite, ``t`` non-decreasing over a positive duration, unit base
quaternions, phases consistent with ``t``). Every refusal is a
:class:`~planner.errors.ResultFileError` naming the field.
"""

from __future__ import annotations

import io
import json
import math
import os
import struct
import tokenize
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

import robots
from planner.errors import ResultFileError, RobotError
from planner.kinematics import QUATERNION_TOLERANCE, unit_norm_blocks
from planner.schemes import SCHEMES

FORMAT = "cwc-planner-solution"
FORMAT_VERSION = 1
MAX_FILE_BYTES = 256 * 2**20
"""Largest total uncompressed size of a result file's members, bytes."""
MAX_META_BYTES = 4 * 2**20
"""Largest uncompressed size of a result file's JSON metadata, bytes."""
PHASE_TOLERANCE = 1e-6
"""Allowed mismatch (s) between a stored phase duration and the span of its knot times."""
META_KEYS = (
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
"""Keys every file's metadata holds (optional: ``surfaces``, for stances off the ground, and
``robot_source``, for a robot loaded from its files)."""
_FIELDS = (*META_KEYS[4:], "surfaces")  # metadata that is a Solution field as stored
_CONE_KEYS = ("half_length", "half_width", "mu")
_KEYFRAME_KEYS = ("t", "point", "q", "com", "frames", "posture", "tolerance")
_READ_ERRORS = (
    zipfile.BadZipFile,  # a damaged directory or a CRC mismatch
    zlib.error,  # damaged compressed data
    struct.error,  # a damaged local header
    OSError,
    EOFError,
    ValueError,  # numpy's header parser, zipfile's own checks
    tokenize.TokenError,  # numpy's header parser on a header with a damaged bracket
    OverflowError,
    NotImplementedError,  # an unsupported compression method
    RuntimeError,  # an encrypted member
)
"""What reading a damaged or foreign archive may raise (the file is then not a result)."""


def encode(fields: Mapping[str, Any], path: str | os.PathLike) -> bytes:
    """The archive of a solution's ``fields`` (the :class:`~planner.solution.Solution`
    attributes but ``solver_state``), checked as :func:`read` checks a file.

    Raises
    ------
    ResultFileError
        ``"cannot write <path>: ..."`` naming the field that would not load back (a NaN, a
        shape that does not fit the robot, metadata that JSON cannot hold, ...).
    """
    contacts = list(fields["wrenches"])
    arrays = {key: fields[key] for key in ("t", "q", "v", "a")}
    if fields["tau"] is not None:
        arrays["tau"] = fields["tau"]
    for name in contacts:
        arrays[f"wrench/{name}"] = fields["wrenches"][name]
        arrays[f"active/{name}"] = fields["active"][name]
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "robot": fields["robot"],
        "contacts": contacts,
        "phase_durations": [float(d) for d in fields["phase_durations"]],
        "phase_knots": [int(k) for k in fields["phase_knots"]],
        **{key: fields[key] for key in _FIELDS[2:]},
        **({} if fields.get("robot_source") is None else {"robot_source": fields["robot_source"]}),
    }
    try:
        text = json.dumps(meta, default=_json_default)
    except (TypeError, ValueError) as exc:  # an object JSON cannot hold, a circular reference
        raise ResultFileError(f"cannot write {path}: {exc}", name="meta", value=None) from exc
    arrays["meta"] = np.frombuffer(text.encode(), np.uint8)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    _ResultFile(f"cannot write {path}", buffer).read()  # raises naming the field
    return buffer.getvalue()


def read(path: str | os.PathLike) -> dict[str, Any]:
    """The fields of the solution stored at ``path`` (keyword arguments of
    :class:`~planner.solution.Solution`), the file checked first (see the module docstring).

    Raises
    ------
    ResultFileError
        If it is not a cwc-planner result ("not a cwc-planner result: ..."), or a field is
        missing, unknown, of the wrong type, shape or value; ``name`` is the field
        (``"robot"``, ``"q"``, ``"wrench/left_foot"``, ``"keyframes[2].q"``).
    """
    return _ResultFile(path).read()


def _brief(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_finite(value: Any) -> bool:
    return _is_number(value) and math.isfinite(value)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _finite_list(value: Any, size: int, free: bool = False) -> bool:
    """``value`` is a list of ``size`` finite numbers (``None`` allowed when ``free``)."""
    return (
        isinstance(value, list)
        and len(value) == size
        and all((free and x is None) or _is_finite(x) for x in value)
    )


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot store {type(obj).__name__} in solution metadata")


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

    def __init__(self, path: os.PathLike | str, source: io.BytesIO | None = None) -> None:
        self.path = path  # how messages name the file
        self.source = path if source is None else source  # what is read

    # ------------------------------------------------------------ errors
    def foreign(self, reason: str, name: str = "file") -> ResultFileError:
        return ResultFileError(f"{self.path} is not a cwc-planner result: {reason}", name=name, value=None)

    def bad(self, name: str, requirement: str, value: Any = None) -> ResultFileError:
        got = "" if value is None else f", got {_brief(value)}"
        return ResultFileError(f"{self.path}: {name} {requirement}{got}", name=name, value=value)

    # ------------------------------------------------------------ reading
    def read(self) -> dict[str, Any]:
        try:
            archive = zipfile.ZipFile(self.source)
        except _READ_ERRORS as exc:
            raise self.foreign(f"not a readable zip/npz archive ({exc})") from exc
        with archive:
            members = self.directory(archive)
            meta = self.meta(archive, members.pop("meta"))
            headers = {key: self.header(archive, key, info) for key, info in members.items()}
            return self.fields(archive, meta, headers)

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
        self.version(meta.get("format_version"))
        missing = [key for key in META_KEYS if key not in meta]
        if missing:
            raise self.bad(missing[0], f"is missing from the metadata (missing: {', '.join(missing)})")
        unknown = sorted(set(meta) - set(META_KEYS) - {"surfaces", "robot_source"})  # optional
        if unknown:
            raise self.bad(unknown[0], f"is not a metadata field of format {FORMAT_VERSION}", unknown)
        return meta

    def version(self, version: Any) -> None:
        if not _is_int(version) or version < 1:
            raise self.bad("format_version", "must be a positive integer", version)
        if version > FORMAT_VERSION:
            raise self.bad(
                "format_version",
                f"is {version}: written by a newer cwc-planner (this one reads up to {FORMAT_VERSION})",
            )

    # ------------------------------------------------------------ checking, field by field
    def fields(self, archive: zipfile.ZipFile, meta: dict[str, Any], headers: dict[str, _Header]) -> dict:
        """The checked fields of the solution (keyword arguments of ``Solution``)."""
        robot = self.robot(meta["robot"], meta.get("robot_source"))
        contacts = self.contacts(meta["contacts"], robot)
        self.names(meta)
        K = self.headers(headers, contacts, robot)
        arrays = {key: self.data(archive, key, header) for key, header in headers.items()}
        arrays = {key: self.values(key, array) for key, array in arrays.items()}
        self.times(arrays["t"], meta["scheme"])
        self.quaternions(arrays["q"], robot.model)
        self.phases(meta, arrays["t"])
        for key in ("cones", "true_cones"):
            self.cones(key, meta[key], contacts)
        self.objects(meta)
        self.footholds(meta["footholds"], contacts, K)
        surfaces = meta.get("surfaces", {})
        self.surfaces(surfaces, meta["footholds"])
        self.keyframes(meta["keyframes"], robot, K)
        return {
            "robot": meta["robot"],
            "t": arrays["t"],
            "q": arrays["q"],
            "v": arrays["v"],
            "a": arrays["a"],
            "tau": arrays.get("tau"),
            "wrenches": {c: arrays[f"wrench/{c}"] for c in contacts},
            "active": {c: arrays[f"active/{c}"] for c in contacts},
            **{key: meta[key] for key in _FIELDS[:-1]},
            "surfaces": surfaces,
            "robot_source": meta.get("robot_source"),
        }

    def robot(self, name: Any, source: Any) -> robots.Robot:
        """The result's robot (:func:`robots.load_for`: a catalogue name, or a path and the record
        of its files)."""
        try:
            return robots.load_for(name, source)
        except RobotError as error:
            key = "robot_source" if error.name == "robot_source" else "robot"
            raise self.bad(key, f"must be a catalogued robot or a robot path ({error})", name) from None

    def contacts(self, contacts: Any, robot: robots.Robot) -> list[str]:
        if (
            not isinstance(contacts, list)
            or not all(isinstance(c, str) and c in robot.contacts for c in contacts)
            or len(set(contacts)) != len(contacts)
        ):
            raise self.bad(
                "contacts",
                f"must list distinct contacts of {robot.name} ({', '.join(robot.contacts)})",
                contacts,
            )
        return contacts

    def names(self, meta: dict[str, Any]) -> None:
        """The scheme and the dynamics model are known ones."""
        from planner.dynamics import DYNAMICS

        for key, known in (("scheme", SCHEMES), ("dynamics", DYNAMICS)):
            if not isinstance(meta[key], str) or meta[key] not in known:
                raise self.bad(key, f"must be one of {', '.join(known)}", meta[key])

    def headers(self, headers: dict[str, _Header], contacts: list[str], robot: robots.Robot) -> int:
        """The arrays are those of ``contacts``, of numeric dtypes and of the shapes the knot count
        (returned) and the robot give."""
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
        model = robot.model
        widths = {"q": model.nq, "v": model.nv, "a": model.nv, "tau": model.nv - 6}
        widths.update({f"wrench/{c}": 6 for c in contacts})
        for key, header in headers.items():
            shape = (K, widths[key]) if key in widths else (K,)
            if header.shape != shape:
                requirement = f"must have shape {shape} (K = {K} knots, robot {robot.name})"
                raise self.bad(key, requirement, header.shape)
            active = key.startswith("active/")
            if header.dtype.kind not in ("biu" if active else "fiu"):
                requirement = "must be boolean (or integers 0 and 1)" if active else "must be numeric"
                raise self.bad(key, requirement, str(header.dtype))
        return K

    def values(self, key: str, array: np.ndarray) -> np.ndarray:
        """An ``active/`` array as booleans (from 0 and 1), any other as finite floats."""
        if key.startswith("active/"):
            if array.dtype.kind != "b" and not np.all((array == 0) | (array == 1)):
                raise self.bad(key, "must be boolean (or integers 0 and 1)", str(array.dtype))
            return array.astype(bool)
        if not np.all(np.isfinite(array)):
            bad = np.argwhere(~np.isfinite(array))[0]
            raise self.bad(key, f"must be finite (entry {tuple(int(i) for i in bad)})", array[tuple(bad)])
        return array.astype(float, copy=False)

    def times(self, t: np.ndarray, scheme_name: str) -> None:
        """``t`` is non-decreasing over a positive duration, on a grid of the scheme."""
        if np.any(np.diff(t) < 0):
            k = int(np.argmax(np.diff(t) < 0))
            raise self.bad(
                "t", f"must be non-decreasing (t[{k + 1}] < t[{k}])", [float(t[k]), float(t[k + 1])]
            )
        if not t[-1] > t[0]:
            raise self.bad("t", "must span a positive duration", float(t[-1] - t[0]))
        scheme = SCHEMES[scheme_name]
        if (len(t) - 1) % scheme.points_per_interval:
            raise self.bad(
                "t", f"must have an odd number of knots with {scheme} (intervals + midpoints)", len(t)
            )

    def quaternions(self, q: np.ndarray, model: Any) -> None:
        norms = np.concatenate([np.linalg.norm(q[:, s], axis=1)[:, None] for s in unit_norm_blocks(model)], 1)
        if norms.size and np.any(np.abs(norms - 1) > QUATERNION_TOLERANCE):
            k = int(np.argwhere(np.abs(norms - 1) > QUATERNION_TOLERANCE)[0, 0])
            raise self.bad("q", f"must hold unit quaternions (knot {k})", float(norms[k].max()))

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
        if not isinstance(durations, list) or not all(_is_finite(d) for d in durations):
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

    def cones(self, key: str, cones: Any, contacts: list[str]) -> None:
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
            self.cone(field_name, cone)

    def cone(self, field_name: str, cone: dict[str, Any]) -> None:
        from planner.cwc import FRICTION_MODELS

        unknown = sorted(set(cone) - {*_CONE_KEYS, "friction"})
        if unknown:
            raise self.bad(f"{field_name}.{unknown[0]}", "is not a cone parameter", unknown)
        for size in _CONE_KEYS:
            value = cone.get(size)
            if not _is_finite(value) or value <= 0:
                raise self.bad(f"{field_name}.{size}", "must be a positive finite number", value)
        if "friction" in cone and cone["friction"] not in FRICTION_MODELS:
            raise self.bad(
                f"{field_name}.friction", f"must be one of {', '.join(FRICTION_MODELS)}", cone["friction"]
            )

    def objects(self, meta: dict[str, Any]) -> None:
        """The provenance fields: JSON objects, a problem name, version strings."""
        for key in ("stats", "parameters", "versions", "footholds"):
            if not isinstance(meta[key], dict):
                raise self.bad(key, "must be a JSON object", meta[key])
        if not isinstance(meta["problem"], str):
            raise self.bad("problem", "must be a string", meta["problem"])
        if not all(isinstance(v, str) for v in meta["versions"].values()):
            raise self.bad("versions", "must map packages to version strings", meta["versions"])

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

    def keyframes(self, keyframes: Any, robot: robots.Robot, K: int) -> None:
        if not isinstance(keyframes, list):
            raise self.bad("keyframes", "must be a list", keyframes)
        for i, kf in enumerate(keyframes):
            where = f"keyframes[{i}]"
            if not isinstance(kf, dict):
                raise self.bad(where, "must be a JSON object", kf)
            unknown = sorted(set(kf) - set(_KEYFRAME_KEYS))
            if unknown:
                raise self.bad(f"{where}.{unknown[0]}", "is not a keyframe field", unknown)
            self.keyframe_point(where, kf, robot.model.nq, K)
            self.keyframe_targets(where, kf, robot)

    def keyframe_point(self, where: str, kf: dict[str, Any], nq: int, K: int) -> None:
        """The keyframe's knot, time and configuration."""
        if not _is_int(kf.get("point")) or not 0 <= kf["point"] < K:
            raise self.bad(f"{where}.point", f"must be a knot index in [0, {K})", kf.get("point"))
        if "t" in kf and not _is_finite(kf["t"]):
            raise self.bad(f"{where}.t", "must be a finite time (s)", kf["t"])
        if "q" in kf and not _finite_list(kf["q"], nq):
            raise self.bad(f"{where}.q", f"must be a configuration of nq = {nq} finite numbers", kf["q"])

    def keyframe_targets(self, where: str, kf: dict[str, Any], robot: robots.Robot) -> None:
        """The keyframe's tolerance, CoM, frame and posture targets."""
        targets = kf.get("com") is not None or kf.get("frames") or kf.get("posture")
        tolerance = kf.get("tolerance", 0.0)
        if (targets and "tolerance" not in kf) or not (_is_finite(tolerance) and tolerance >= 0):
            raise self.bad(f"{where}.tolerance", "must be a finite number >= 0 (m or rad)", tolerance)
        if kf.get("com") is not None and not _finite_list(kf["com"], 3, free=True):
            raise self.bad(f"{where}.com", "must be 3 finite numbers or null (m)", kf["com"])
        self.keyframe_frames(where, kf.get("frames", {}), robot)
        self.keyframe_posture(where, kf.get("posture", {}), robot)

    def keyframe_frames(self, where: str, frames: Any, robot: robots.Robot) -> None:
        if not isinstance(frames, dict):
            raise self.bad(f"{where}.frames", "must be an object {frame: [x, y, z]}", frames)
        for frame, target in frames.items():
            if not robot.model.existFrame(frame) or not _finite_list(target, 3, free=True):
                raise self.bad(
                    f"{where}.frames[{frame}]",
                    f"must be a frame of {robot.name} at 3 finite numbers or null (m)",
                    target,
                )

    def keyframe_posture(self, where: str, posture: Any, robot: robots.Robot) -> None:
        model = robot.model
        if not isinstance(posture, dict):
            raise self.bad(f"{where}.posture", "must be an object {joint: position}", posture)
        for joint, value in posture.items():
            known = model.existJointName(joint) and model.nqs[model.getJointId(joint)] == 1
            if not known or not _is_finite(value):
                raise self.bad(
                    f"{where}.posture[{joint}]",
                    f"must be a 1-DoF joint of {robot.name} at a finite position",
                    value,
                )
