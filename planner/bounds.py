"""Bounds and initial point of the NLP's decision variables (:class:`planner.layout.Layout`).

Per point: the one-degree-of-freedom joints' position limits (on ``dq``, around the guess) and
velocity limits, the keyframes' postures (within their tolerance), rest at the ends
(``start_at_rest``, ``end_at_rest``; ``end_static`` also holds the acceleration), the variables
of an unloaded contact at zero (and those its model holds at zero,
:meth:`planner.dynamics.ContactVariables.zero_columns`), the torques in [-1, 1] (their limits) times
:attr:`planner.problem.Problem.torque_fraction` (the tracking margin).
The durations are fixed unless free (then within their range), a foothold fixed where its stance
sets it. The rows' bounds are set with the rows (:meth:`planner.assembly.Block.select`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from planner.dynamics import ContactVariables
from planner.errors import ProblemError
from planner.guess import InitialGuess
from planner.layout import Layout
from planner.problem import Problem
from planner.schedule import Schedule


def variable_bounds(
    problem: Problem,
    schedule: Schedule,
    layout: Layout,
    guess: InitialGuess,
    contact_vars: Mapping[str, ContactVariables],
    tau_scale: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lbx, ubx, x0)`` (n_variables,) each: the bounds, and the initial guess clipped into them.

    Raises
    ------
    ProblemError
        If a keyframe's posture is outside its joint's limits.
    """
    K, n_x, sl = layout.n_points, layout.n_x, layout.slices
    lbx = np.full((K, n_x), -np.inf)
    ubx = np.full((K, n_x), np.inf)
    x0 = np.zeros((K, n_x))
    x0[:, sl["v"]] = guess.v
    x0[:, sl["a"]] = guess.a
    _joint_limits(problem.robot.model, guess, lbx, ubx)
    _postures(problem.robot.model, schedule, guess, lbx, ubx)
    for end, flag in ((0, problem.start_at_rest), (K - 1, problem.end_at_rest)):
        if flag:
            lbx[end, sl["v"]] = ubx[end, sl["v"]] = 0.0
    if problem.end_static:  # held in static equilibrium at the last point
        for part in ("v", "a"):
            lbx[K - 1, sl[part]] = ubx[K - 1, sl[part]] = 0.0
    for i, c in enumerate(schedule.contacts):
        columns = sl[c]
        lbx[~schedule.loaded[i], columns] = ubx[~schedule.loaded[i], columns] = 0.0
        x0[:, columns] = guess.z[c]
        zero = contact_vars[c].zero_columns()
        if zero:
            fixed = slice(columns.start + zero.start, columns.start + zero.stop)
            lbx[:, fixed] = ubx[:, fixed] = 0.0
    if layout.n_tau:
        limit = problem.torque_fraction
        lbx[:, sl["tau"]], ubx[:, sl["tau"]] = -limit, limit
        x0[:, sl["tau"]] = np.clip(guess.tau / tau_scale, -limit, limit)
    x0 = np.clip(x0, lbx, ubx)
    t_lo = np.array([ph.duration[0] if ph.free else ph.duration for ph in problem.phases])
    t_hi = np.array([ph.duration[1] if ph.free else ph.duration for ph in problem.phases])
    n_st = layout.n_stance_columns
    s_lo, s_hi = np.full((n_st, 3), -np.inf), np.full((n_st, 3), np.inf)
    s0 = np.zeros((n_st, 3))
    for j, stance in enumerate(schedule.stances):
        s0[j] = guess.footholds[j]
        if stance.placement is not None:
            s_lo[j] = s_hi[j] = stance.placement
    if not schedule.stances:
        s_lo[:] = s_hi[:] = 0.0
    return (
        layout.pack(lbx, t_lo, s_lo),
        layout.pack(ubx, t_hi, s_hi),
        layout.pack(x0, guess.durations, s0),
    )


def _joint_limits(model: pin.Model, guess: InitialGuess, lbx: np.ndarray, ubx: np.ndarray) -> None:
    """Position limits of the one-degree-of-freedom joints on ``dq`` (around the guessed
    configuration), velocity limits on ``v``; infinite where the model's are (> 1e10)."""
    nv = model.nv
    one_dof = [j for j in range(2, model.njoints) if model.nqs[j] == 1 and model.nvs[j] == 1]
    iq = np.array([model.idx_qs[j] for j in one_dof], int)
    iv = np.array([model.idx_vs[j] for j in one_dof], int)
    q_lo, q_hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
    q_lo = np.where(q_lo < -1e10, -np.inf, q_lo)
    q_hi = np.where(q_hi > 1e10, np.inf, q_hi)
    lbx[:, iv] = q_lo - guess.q[:, iq]
    ubx[:, iv] = q_hi - guess.q[:, iq]
    vmax = np.where(model.velocityLimit[iv] > 1e10, np.inf, model.velocityLimit[iv])
    lbx[:, nv + iv], ubx[:, nv + iv] = -vmax, vmax


def _postures(
    model: pin.Model, schedule: Schedule, guess: InitialGuess, lbx: np.ndarray, ubx: np.ndarray
) -> None:
    """Each keyframe's joint postures, within its tolerance, intersected with the joint limits."""
    for kf, k in zip(schedule.keyframes, schedule.keyframe_points, strict=True):
        for joint, value in kf.posture.items():
            j = model.getJointId(joint)
            qi, vi = model.idx_qs[j], model.idx_vs[j]
            lo, hi = (
                value - kf.tolerance - guess.q[k, qi],
                value + kf.tolerance - guess.q[k, qi],
            )
            if lo > ubx[k, vi] + 1e-12 or hi < lbx[k, vi] - 1e-12:
                raise ProblemError(
                    f"infeasible keyframe at point {k}: {joint} = {value:.4f} is outside its limits "
                    f"[{model.lowerPositionLimit[qi]:.4f}, {model.upperPositionLimit[qi]:.4f}]",
                    name=f"posture[{joint}]",
                    value=value,
                )
            lbx[k, vi], ubx[k, vi] = max(lo, lbx[k, vi]), min(hi, ubx[k, vi])
