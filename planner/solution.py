"""Solution of a planning problem: arrays at the knots, interpolation, files.

A :class:`Solution` holds everything needed to look at, check and replay a
motion without the solver: the knot times ``t`` (s), configurations ``q``
(pinocchio layout), velocities ``v`` and accelerations ``a`` (pinocchio's
tangent space: base linear and angular velocity in the base frame, then joint
rates), joint torques ``tau`` for full dynamics, and one contact wrench per
contact (N, N m; exerted by the ground on the foot, in the sole frame at the
sole centre; zero where the contact is inactive).

Files are ``.npz`` archives with a JSON ``meta`` entry (:mod:`planner.result_file`); they
are written atomically (temporary file + rename) and load without a solver: no NLP is built
and Ipopt is not loaded (CasADi is imported, with the cone, scheme and dynamics modules that
the checks and the interpolation use).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from planner import result_file
from planner.contact import cone_from_spec, loaded_points
from planner.environment import Surface, surface_from_record
from planner.files import atomic_write
from planner.kinematics import foothold_placement, surface_placement
from planner.schemes import scheme_named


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

    def cwc_margins(self, normalized: bool = False, min_force: float = 0.0) -> dict[str, float]:
        """``{contact: smallest margin of its wrench in its planning cone}`` over the points where
        the contact carries load (:meth:`loaded`) with a normal force of at least ``min_force`` N.

        The margins are the slacks of the cone's face rows,
        :meth:`~planner.cwc.ContactWrenchCone.margins` (N for the friction rows, N m for the CoP
        and yaw rows), or with ``normalized`` the unit-free
        :meth:`~planner.cwc.ContactWrenchCone.normalized_margins` (1 at the cone's centre line,
        0 on a face); negative outside the cone. A contact without a cone (``cones``) or never
        so loaded is left out.
        """
        out = {}
        for contact, spec in self.cones.items():
            wrenches = self.wrenches[contact]
            wrenches = wrenches[self.loaded(contact) & (wrenches[:, 2] >= min_force)]
            if len(wrenches):
                cone = cone_from_spec(spec)
                margins = cone.normalized_margins(wrenches) if normalized else cone.margins(wrenches)
                out[contact] = float(np.min(margins))
        return out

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
        """Interpolate ``q, v, a``, the wrenches and the joint torques (``"tau"``, full dynamics
        only) at ``times`` (s) with the scheme's interpolant.

        ``model`` is the robot's pinocchio model (``robots.load_for(solution.robot,
        solution.robot_source).model``).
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
        torques: list[np.ndarray] = []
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
            if self.tau is not None:
                torques.append(sum(weight * self.tau[j] for j, weight in point.weights))
        result = {key: np.array(value) for key, value in out.items()}
        if self.tau is not None:
            result["tau"] = np.array(torques)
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
        fields = {key: value for key, value in vars(self).items() if key != "solver_state"}
        atomic_write(path, result_file.encode(fields, path))
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Solution:
        """Read a file written by :meth:`save`, checking it against the format first.

        The zip directory is read before any member: members larger than their own
        array header declares, or all together over
        :data:`~planner.result_file.MAX_FILE_BYTES` uncompressed
        (:data:`~planner.result_file.MAX_META_BYTES` for the metadata), are refused before
        they are inflated (:mod:`planner.result_file`).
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
        return cls(**result_file.read(path))


def active_between(times: np.ndarray, t: np.ndarray, active: np.ndarray) -> np.ndarray:
    """(n,) ``active`` (given at the increasing times ``t``, s) at ``times``: between two of
    ``t`` only when it holds at both; held beyond the ends."""
    return np.interp(times, t, np.asarray(active, dtype=float)) == 1.0
