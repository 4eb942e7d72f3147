"""Configurations, the ground plane z = 0, footholds on it and on surfaces, and inverse kinematics.

Pinocchio numerics only. A configuration ``q`` is pinocchio's (``[x y z qx qy qz qw, joints]``);
its quaternion (and unit complex) blocks have unit norm within :data:`QUATERNION_TOLERANCE`.

A foothold is a sole placement flat on the ground, given as ``(x, y, yaw)`` (m, m, rad):
the sole frame's origin at ``(x, y, 0)`` in the world, its z axis along the world's,
its x axis at heading ``yaw``. On a :class:`planner.environment.Surface`, ``(x, y, yaw)`` is
the in-plane pose in the surface frame (:func:`surface_placement`, :func:`in_plane_pose`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np
import pinocchio as pin

from planner.environment import Surface

QUATERNION_TOLERANCE = 1e-6
"""Allowed deviation from 1 of the norm of a quaternion in a configuration (given or stored)."""


def unit_norm_blocks(model: pin.Model) -> list[slice]:
    """Slices of ``q`` that hold unit quaternions (free flyer, spherical) or unit complexes."""
    blocks = []
    for j in range(1, model.njoints):
        nq, nv, start = model.nqs[j], model.nvs[j], model.idx_qs[j]
        if nq == nv + 1:
            size = 4 if nq >= 4 else 2
            blocks.append(slice(start + nq - size, start + nq))
    return blocks


class PlacementTarget(Protocol):
    """A world position (3,) in m (NaN entries free) and an optional rotation (3, 3)."""

    position: np.ndarray
    rotation: np.ndarray | None


class Targets(Protocol):
    """The targets :func:`solve_ik` reads from a keyframe."""

    posture: Mapping[str, float]
    com: np.ndarray | None
    frames: Mapping[str, PlacementTarget]


def yaw_of(rotation: np.ndarray) -> float:
    """Yaw (rad) of a rotation matrix: the heading of its x axis in the ground plane."""
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def foothold_of(placement: pin.SE3) -> np.ndarray:
    """``(x, y, yaw)`` of a sole placement projected on the ground plane (m, rad)."""
    return np.array([*placement.translation[:2], yaw_of(placement.rotation)])


def foothold_placement(foothold: np.ndarray) -> pin.SE3:
    """Sole placement on the ground of ``(x, y, yaw)``: the inverse of :func:`foothold_of`."""
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, foothold[2]), np.array([foothold[0], foothold[1], 0.0]))


def surface_placement(surface: Surface, pose: np.ndarray) -> pin.SE3:
    """Placement of a contact frame at in-plane pose ``(x, y, yaw)`` (m, m, rad) in the surface
    frame: :meth:`planner.environment.Surface.placement` as a pinocchio SE3 (world)."""
    rotation, translation = surface.placement(float(pose[0]), float(pose[1]), float(pose[2]))
    return pin.SE3(rotation, translation)


def in_plane_pose(surface: Surface, placement: pin.SE3) -> tuple[np.ndarray, float]:
    """``(x, y, yaw)`` of a world placement projected on the surface plane, and its height (m).

    The inverse of :func:`surface_placement` for placements on the plane (height 0, z axis
    along the normal): position and x axis expressed in the surface frame, the x axis projected
    on the plane for the yaw.
    """
    local = surface.rotation.T @ (placement.translation - surface.translation)
    x_axis = surface.rotation.T @ placement.rotation[:, 0]
    return np.array([local[0], local[1], float(np.arctan2(x_axis[1], x_axis[0]))]), float(local[2])


def solve_ik(
    model: pin.Model,
    q_start: np.ndarray,
    soles: dict[str, pin.SE3],
    keyframe: Targets | None = None,
    iterations: int = 100,
) -> np.ndarray:
    """Configuration near ``q_start`` with soles at their placements and keyframe targets met.

    ``soles`` maps frame names to world placements; ``keyframe`` (a
    :class:`planner.problem.Keyframe`, or anything with its three target fields) adds
    joint positions (rad or m), a world CoM position (m, NaN entries free) and world
    frame targets. Damped Gauss–Newton on pinocchio's frame and CoM Jacobians; joints
    named in the posture are set first and held; joint limits are enforced by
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
