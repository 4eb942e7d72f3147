"""The initial guess, with pinocchio numerics only.

1. the posture at every keyframe is solved by damped least squares (supporting
   soles on their footholds, keyframe targets met, joints within limits, closest
   to the previous keyframe posture; :func:`planner.kinematics.solve_ik`);
2. between keyframes, configurations are interpolated on the Lie group
   (``pin.interpolate``) and projected back onto the footholds by the same IK;
3. velocities and accelerations are finite differences of that path; the body
   weight is shared equally by the loaded soles (not those lifting off or touching down).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.constants import GRAVITY
from planner.contact import external_forces
from planner.dynamics import ContactVariables, dynamics_named
from planner.kinematics import in_plane_pose, solve_ik, surface_placement
from planner.problem import Problem
from planner.schedule import Schedule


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


def initial_guess(
    problem: Problem, schedule: Schedule, contact_vars: Mapping[str, ContactVariables]
) -> InitialGuess:
    """Initial guess of ``problem`` on its ``schedule`` (see the module docstring);
    ``contact_vars`` gives each contact's variables (their guess for a share of m g)."""
    grid, model = schedule.grid, problem.robot.model
    K = grid.n_points
    durations = problem.duration_guesses()
    times = grid.times(durations)
    frames = {c: problem.robot.contacts[c].frame for c in schedule.contacts}
    footholds: list[np.ndarray | None] = [s.placement for s in schedule.stances]

    def soles_at(k: int, q: np.ndarray) -> dict[str, pin.SE3]:
        """Sole targets at point k; a free foothold is taken where the foot is in q."""
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        soles = {}
        for j, stance in enumerate(schedule.stances):
            if stance.first <= k <= stance.last:
                surface = problem.environment.surface(stance.surface)
                if footholds[j] is None:  # where the sole is, moved onto the surface rectangle
                    oMf = data.oMf[model.getFrameId(frames[stance.contact])]
                    footholds[j] = in_plane_pose(surface, oMf)[0]
                    sole = problem.robot.contacts[stance.contact]
                    reach = np.array([surface.half_length, surface.half_width]) - np.hypot(
                        sole.half_length, sole.half_width
                    )
                    footholds[j][:2] = np.clip(footholds[j][:2], -np.maximum(reach, 0), np.maximum(reach, 0))
                soles[frames[stance.contact]] = surface_placement(surface, footholds[j])
        return soles

    anchors = {0: problem.q0.copy()}
    for kf, k in sorted(zip(schedule.keyframes, schedule.keyframe_points, strict=True), key=lambda x: x[1]):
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
    loaded = schedule.loaded
    for i, c in enumerate(schedule.contacts):
        n_loaded = loaded.sum(axis=0).clip(min=1)
        z[c] = np.array(
            [
                contact_vars[c].guess(1.0 / n_loaded[k]) if loaded[i, k] else np.zeros(contact_vars[c].size)
                for k in range(K)
            ]
        )
    tau = np.zeros((K, model.nv - 6))
    if dynamics_named(problem.dynamics).torques:
        data = model.createData()
        weight = problem.robot.mass * GRAVITY
        for k in range(K):
            share = np.array([0.0, 0.0, weight / max(loaded[:, k].sum(), 1), 0.0, 0.0, 0.0])
            on = [c for i, c in enumerate(schedule.contacts) if loaded[i, k]]
            fext = external_forces(model, {frames[c]: share for c in on})
            tau[k] = pin.rnea(model, data, q[k], v[k], a[k], fext)[6:]
    footholds_array = np.array([f if f is not None else np.zeros(3) for f in footholds]).reshape(-1, 3)
    return InitialGuess(q, v, a, z, tau, durations, footholds_array)
