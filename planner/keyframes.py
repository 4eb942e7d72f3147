"""Keyframe times, inverse kinematics of keyframe postures, and the initial guess.

The guess is built with pinocchio numerics only:

1. the posture at every keyframe is solved by damped least squares (supporting
   soles on their footholds, keyframe targets met, joints within limits, closest
   to the previous keyframe posture);
2. between keyframes, configurations are interpolated on the Lie group
   (``pin.interpolate``) and projected back onto the footholds by the same IK;
3. velocities and accelerations are finite differences of that path; the body
   weight is shared equally by the loaded soles (not those lifting off or touching down).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from planner.errors import ProblemError
from planner.problem import Boundary, Keyframe, Problem
from planner.transcription import TimeGrid

if TYPE_CHECKING:
    from planner.nlp import NLP


def resolve_point(problem: Problem, grid: TimeGrid, at: float | str | Boundary) -> int:
    """Grid point of a keyframe time: a phase boundary, ``"start"``/``"end"`` or a time (s).

    A time must fall on a grid point (within 1e-9 s) of phases of fixed duration.

    Raises
    ------
    ProblemError
        If the time is outside the horizon, not on a grid point, or after a phase
        of free duration (use a phase boundary there).
    """
    if at == "start":
        return 0
    if at == "end":
        return grid.n_points - 1
    if isinstance(at, Boundary):
        if not 0 <= at.phase < grid.n_phases:
            raise ProblemError(
                f"keyframe at the {at}: the problem has {grid.n_phases} phases", name="at", value=at
            )
        return grid.phase_start_point(at.phase + (at.side == "end"))
    durations = np.array([ph.duration_guess for ph in problem.phases])
    times = grid.times(durations)
    if at > times[-1] + 1e-9:
        raise ProblemError(
            f"keyframe at t = {at} s is after the end of the horizon ({times[-1]:.3f} s)", name="at", value=at
        )
    k = int(np.argmin(np.abs(times - at)))
    if abs(times[k] - at) > 1e-9:
        raise ProblemError(
            f"keyframe at t = {at} s is not on a grid point (nearest {times[k]:.4f} s); "
            "use a phase boundary or change the knots",
            name="at",
            value=at,
        )
    phases_before = [p for p in range(grid.n_phases) if grid.phase_start_point(p) < k]
    if any(problem.phases[p].free for p in phases_before):
        raise ProblemError(
            f"keyframe at t = {at} s lies after a phase of free duration; give it as a phase boundary",
            name="at",
            value=at,
        )
    return k


@dataclass
class InitialGuess:
    """Initial guess on the grid: ``q`` (K, nq), ``v``, ``a`` (K, nv), scaled
    contact variables ``z[contact]`` (K, size), ``tau`` (K, nv - 6) N m,
    ``durations`` (s), ``footholds`` (n_stances, 3) as (x, y, yaw)."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    z: dict[str, np.ndarray]
    tau: np.ndarray
    durations: np.ndarray
    footholds: np.ndarray


def yaw_of(rotation: np.ndarray) -> float:
    """Yaw (rad) of a rotation matrix: the heading of its x axis in the ground plane."""
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def foothold_of(placement: pin.SE3) -> np.ndarray:
    """``(x, y, yaw)`` of a sole placement projected on the ground plane (m, rad)."""
    return np.array([*placement.translation[:2], yaw_of(placement.rotation)])


def foothold_placement(foothold: np.ndarray) -> pin.SE3:
    """Sole placement on the ground of ``(x, y, yaw)``: the inverse of :func:`foothold_of`."""
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, foothold[2]), np.array([foothold[0], foothold[1], 0.0]))


def solve_ik(
    model: pin.Model,
    q_start: np.ndarray,
    soles: dict[str, pin.SE3],
    keyframe: Keyframe | None = None,
    iterations: int = 100,
) -> np.ndarray:
    """Configuration near ``q_start`` with soles at their placements and keyframe targets met.

    Damped Gauss–Newton on pinocchio's frame and CoM Jacobians; joints named in the
    keyframe's posture are set first and held; joint limits are enforced by
    clipping. Returns the best configuration found (the caller's NLP does the rest).
    """
    data = model.createData()
    q = q_start.copy()
    held = np.zeros(model.nv, bool)
    if keyframe is not None:
        for joint, value in keyframe.posture.items():
            j = model.getJointId(joint)
            q[model.idx_qs[j]] = value
            held[model.idx_vs[j]] = True
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    for _ in range(iterations):
        pin.framesForwardKinematics(model, data, q)
        errors, jacobians = [], []
        for frame, target in soles.items():
            fid = model.getFrameId(frame)
            error = target.actInv(data.oMf[fid])
            errors.append(pin.log6(error).vector)
            jacobians.append(pin.Jlog6(error) @ pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL))
        if keyframe is not None:
            if keyframe.com is not None:
                axes = np.isfinite(keyframe.com)
                com = pin.centerOfMass(model, data, q)
                errors.append((com - np.nan_to_num(keyframe.com))[axes])
                jacobians.append(pin.jacobianCenterOfMass(model, data, q)[axes])
            for frame, target in keyframe.frames.items():
                if frame in soles:
                    continue
                fid = model.getFrameId(frame)
                oMf = data.oMf[fid]
                jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
                axes = np.isfinite(target.position)
                errors.append((oMf.translation - np.nan_to_num(target.position))[axes])
                jacobians.append(jac[:3][axes])
                if target.rotation is not None:
                    err = pin.log3(target.rotation.T @ oMf.rotation)
                    errors.append(err)
                    jacobians.append(pin.Jlog3(target.rotation.T @ oMf.rotation) @ oMf.rotation.T @ jac[3:])
        e = np.concatenate(errors) if errors else np.zeros(0)
        if e.size == 0 or np.linalg.norm(e) < 1e-10:
            break
        J = np.vstack(jacobians)[:, ~held]
        step = np.zeros(model.nv)
        step[~held] = -np.linalg.solve(J.T @ J + 1e-6 * np.eye(J.shape[1]), J.T @ e)
        q = pin.integrate(model, q, step)
        q[7:] = np.clip(q[7:], lo, hi)
    return q


def initial_guess(nlp: NLP) -> InitialGuess:
    """Initial guess for :class:`planner.nlp.NLP` (see the module docstring)."""
    problem, grid, model = nlp.problem, nlp.grid, nlp.model
    K = grid.n_points
    durations = np.array([ph.duration_guess for ph in problem.phases])
    times = grid.times(durations)
    frames = {c: problem.robot.contacts[c].frame for c in nlp.contacts}
    footholds: list[np.ndarray | None] = [s.placement for s in nlp.stances]

    def soles_at(k: int, q: np.ndarray) -> dict[str, pin.SE3]:
        """Sole targets at point k; a free foothold is taken where the foot is in q."""
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        soles = {}
        for j, stance in enumerate(nlp.stances):
            if stance.first <= k <= stance.last:
                if footholds[j] is None:
                    oMf = data.oMf[model.getFrameId(frames[stance.contact])]
                    footholds[j] = foothold_of(oMf)
                soles[frames[stance.contact]] = foothold_placement(footholds[j])
        return soles

    anchors = {0: problem.q0.copy()}
    for kf, k in sorted(zip(nlp.keyframes, nlp.keyframe_points, strict=True), key=lambda x: x[1]):
        previous = anchors[max(i for i in anchors if i <= k)]
        anchors[k] = solve_ik(model, previous, soles_at(k, previous), kf)
    keys = sorted(anchors)
    q = np.empty((K, model.nq))
    for k in range(K):
        before = max(i for i in keys if i <= k)
        after = min((i for i in keys if i >= k), default=before)
        if before == after:
            q[k] = anchors[before]
        else:
            s = (times[k] - times[before]) / max(times[after] - times[before], 1e-12)
            q[k] = pin.interpolate(model, anchors[before], anchors[after], s)
        if k not in anchors:
            q[k] = solve_ik(model, q[k], soles_at(k, q[k]), None, iterations=30)
    v = np.zeros((K, model.nv))
    for k in range(K - 1):
        dt = max(times[k + 1] - times[k], 1e-9)
        v[k] = pin.difference(model, q[k], q[k + 1]) / dt
    v[1:-1] = 0.5 * (v[:-2] + v[1:-1])
    v[0] = v[-1] = 0.0
    a = np.gradient(v, times, axis=0) if K > 2 else np.zeros_like(v)
    z = {}
    for i, c in enumerate(nlp.contacts):
        n_loaded = nlp.loaded.sum(axis=0).clip(min=1)
        z[c] = np.array(
            [
                nlp.contact_vars[c].guess(1.0 / n_loaded[k])
                if nlp.loaded[i, k]
                else np.zeros(nlp.contact_vars[c].size)
                for k in range(K)
            ]
        )
    tau = np.zeros((K, model.nv - 6))
    if nlp.full:
        data = model.createData()
        for k in range(K):
            fext = pin.StdVec_Force()
            for _ in range(model.njoints):
                fext.append(pin.Force.Zero())
            for i, c in enumerate(nlp.contacts):
                if nlp.loaded[i, k]:
                    frame = model.frames[model.getFrameId(frames[c])]
                    fz = nlp.weight / nlp.loaded[:, k].sum()
                    fext[frame.parentJoint] += frame.placement.act(
                        pin.Force(np.array([0, 0, fz]), np.zeros(3))
                    )
            tau[k] = pin.rnea(model, data, q[k], v[k], a[k], fext)[6:]
    footholds_array = np.array([f if f is not None else np.zeros(3) for f in footholds]).reshape(-1, 3)
    return InitialGuess(q, v, a, z, tau, durations, footholds_array)
