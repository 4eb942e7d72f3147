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

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.files import atomic_open

FORMAT = "cwc-planner-solution"
FORMAT_VERSION = 1


@dataclass
class Solution:
    """A planned motion sampled at its knots.

    Attributes
    ----------
    robot:
        Catalogue name of the robot (``robots.load(robot)`` rebuilds its model).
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
        ``{"<contact>@<first point>": [x, y, yaw]}`` of every stance (m, rad).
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
        """(K,) bool: ``contact`` carries load at each point: active there and at both
        neighbouring points. Where it lifts off or touches down (active, but not at a
        neighbour) the planner fixes its wrench to zero."""
        on = np.asarray(self.active[contact], dtype=bool)
        return on & np.concatenate([[True], on[:-1]]) & np.concatenate([on[1:], [True]])

    # ------------------------------------------------------------------ interpolation
    def sample(self, times: np.ndarray) -> dict[str, np.ndarray]:
        """Interpolate ``q, v, a`` and the wrenches at ``times`` (s), consistently with the scheme.

        Trapezoidal: ``a`` and the wrenches are linear, ``v`` quadratic (integral of the
        linear ``a``), ``q = q_k (+) (tau v_k + tau^2/(2h) (v_k+1 - v_k))`` on the Lie group.
        Hermite–Simpson: ``q`` and ``v`` are cubic Hermite interpolants of the interval
        ends (in the tangent space at ``q_k``), ``a`` and the wrenches quadratic through
        the ends and the midpoint. A time on a knot is taken at the start of the interval
        that begins there (the last knot: at the end of the last interval, reconstructed
        from the interval's left end; equal to the stored knot when the defects vanish).
        """
        import pinocchio as pin

        import robots

        model = robots.load(self.robot).model
        times = np.atleast_1d(np.asarray(times, float))
        stride = 2 if self.scheme == "hermite-simpson" else 1
        starts = np.arange(0, len(self.t) - 1, stride)
        out = {"q": [], "v": [], "a": []}
        wrenches: dict[str, list] = {c: [] for c in self.contacts}
        for time in times:
            i = int(
                np.clip(np.searchsorted(self.t[starts], time, side="right") - 1, 0, len(starts) - 1)
            )
            k = starts[i]
            h = self.t[k + stride] - self.t[k]
            s = 0.0 if h <= 0 else float(np.clip((time - self.t[k]) / h, 0.0, 1.0))
            if stride == 1:
                v0, v1, a0, a1 = self.v[k], self.v[k + 1], self.a[k], self.a[k + 1]
                dq = h * (s * v0 + s * s / 2 * (v1 - v0))
                v = v0 + h * (s * a0 + s * s / 2 * (a1 - a0))
                a = (1 - s) * a0 + s * a1
                weights = [(k, 1 - s), (k + 1, s)]
            else:
                delta = pin.difference(model, self.q[k], self.q[k + 2])
                h00, h10, h01, h11 = (
                    2 * s**3 - 3 * s**2 + 1,
                    s**3 - 2 * s**2 + s,
                    -2 * s**3 + 3 * s**2,
                    s**3 - s**2,
                )
                dq = h10 * h * self.v[k] + h01 * delta + h11 * h * self.v[k + 2]
                v = (
                    h00 * self.v[k]
                    + h10 * h * self.a[k]
                    + h01 * self.v[k + 2]
                    + h11 * h * self.a[k + 2]
                )
                l0, lm, l1 = 2 * (s - 0.5) * (s - 1), -4 * s * (s - 1), 2 * s * (s - 0.5)
                weights = [(k, l0), (k + 1, lm), (k + 2, l1)]
                a = _combine(self.a, weights)
            out["q"].append(pin.integrate(model, self.q[k], dq))
            out["v"].append(v)
            out["a"].append(a)
            for c in self.contacts:
                wrenches[c].append(_combine(self.wrenches[c], weights))
        result = {key: np.array(value) for key, value in out.items()}
        result["t"] = times
        result["wrenches"] = {c: np.array(w) for c, w in wrenches.items()}
        return result

    def verify(self, tolerance: float = 1e-6):
        """Check the solution with pinocchio numerics; see :func:`planner.verify.verify`."""
        from planner.verify import verify

        return verify(self, tolerance)

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike) -> Path:
        """Write the solution to ``path`` (``.npz``) atomically; returns the path."""
        path = Path(path)
        if path.suffix != ".npz":
            path = (
                path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
            )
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
        }
        arrays["meta"] = np.frombuffer(json.dumps(meta, default=_json_default).encode(), np.uint8)
        with atomic_open(path, "wb") as f:
            np.savez_compressed(f, **arrays)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Solution:
        """Read a file written by :meth:`save`.

        Raises
        ------
        FileNotFoundError
            If the file does not exist.
        ValueError
            If it is not a complete cwc-planner solution file (truncated, other format).
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no solution file at {path}")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: np.array(data[key]) for key in data.files}
            meta = json.loads(arrays.pop("meta").tobytes().decode())
        except (zipfile.BadZipFile, OSError, KeyError, ValueError, EOFError) as exc:
            raise ValueError(f"{path} is not a readable cwc-planner solution file: {exc}") from exc
        if meta.get("format") != FORMAT:
            raise ValueError(
                f"{path} is not a cwc-planner solution file (format {meta.get('format')!r})"
            )
        if meta.get("format_version", 0) > FORMAT_VERSION:
            raise ValueError(
                f"{path} was written by a newer cwc-planner (format {meta['format_version']})"
            )
        contacts = meta.pop("contacts")
        meta.pop("format"), meta.pop("format_version")
        return cls(
            t=arrays["t"],
            q=arrays["q"],
            v=arrays["v"],
            a=arrays["a"],
            tau=arrays.get("tau"),
            wrenches={c: arrays[f"wrench/{c}"] for c in contacts},
            active={c: arrays[f"active/{c}"].astype(bool) for c in contacts},
            **meta,
        )


def _combine(values: np.ndarray, weights: list[tuple[int, float]]) -> np.ndarray:
    """Weighted sum of rows of ``values``."""
    return sum(weight * values[i] for i, weight in weights)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot store {type(obj).__name__} in solution metadata")
