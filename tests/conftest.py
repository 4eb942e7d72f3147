"""Shared test data: a synthetic Talos solution (no solver needed)."""

from __future__ import annotations

import os

import numpy as np

import robots
from planner import Solution
from planner.constants import GRAVITY

SWAYING_JOINTS = {
    "torso_1_joint": 0.5,
    "torso_2_joint": 0.2,
    "arm_left_1_joint": 0.6,
    "arm_right_1_joint": -0.6,
    "arm_left_4_joint": -0.5,
    "head_1_joint": 0.4,
}
PLANNING = {"scale": 0.7, "mu": 0.4}  # planning cone: sole half sizes times 0.7, mu 0.4
os.environ["PLANNER_COMPILE"] = "0"  # no background compiles (2 cores); tests/test_codegen.py turns it on
if not os.environ.get("DISPLAY"):  # as planner.sim does, before any test module imports mujoco
    os.environ.setdefault("MUJOCO_GL", "egl")


def synthetic_solution(
    robot: robots.Robot,
    knots: int = 41,
    duration: float = 2.0,
    phase_knots: list[int] | None = None,
    scheme: str = "trapezoidal",
    full: bool = True,
) -> Solution:
    """A plausible Talos result over ``duration`` s at ``knots`` points.

    The base and legs stay in the reference posture while the torso, head and arms sway
    (:data:`SWAYING_JOINTS`, rad, one period), so some links move and others do not. Three
    phases start at ``phase_knots`` (even, so Hermite–Simpson intervals fit; by default at a
    third and two thirds); the right foot is off the ground strictly inside the middle one.
    Both feet share m g where both are on the ground, with a moving CoP inside the planning
    cone (:data:`PLANNING`); ``full`` adds joint torques (0.8 tau_max, sinusoidal). The
    metadata has every field a result file holds: stats (with a NaN), parameters, versions,
    a keyframe with CoM, frame and posture targets at the second phase's start, footholds.
    """
    phases = phase_knots or [0, knots // 3 // 2 * 2, 2 * knots // 3 // 2 * 2]
    t = np.linspace(0.0, duration, knots)
    omega = 2 * np.pi / duration
    q = np.tile(robot.q0, (knots, 1))
    v, a = np.zeros((knots, robot.nv)), np.zeros((knots, robot.nv))
    for name, amplitude in SWAYING_JOINTS.items():
        iq, iv = robot.joint_index(name), robot.model.idx_vs[robot.model.getJointId(name)]
        q[:, iq] += amplitude * np.sin(omega * t)
        v[:, iv] = amplitude * omega * np.cos(omega * t)
        a[:, iv] = -amplitude * omega**2 * np.sin(omega * t)
    active = {"left_foot": np.ones(knots, bool), "right_foot": np.ones(knots, bool)}
    active["right_foot"][phases[1] + 1 : phases[2]] = False
    weight = robot.mass * GRAVITY
    wrenches, cones, true_cones = {}, {}, {}
    for i, contact in enumerate(active):
        sole = robot.contacts[contact]
        X, Y = PLANNING["scale"] * sole.half_length, PLANNING["scale"] * sole.half_width
        share = np.where(active["right_foot"], 0.5, 1.0 if contact == "left_foot" else 0.0)
        fz = share * weight
        cop_x, cop_y = 0.8 * X * np.sin(omega * t + i), 0.5 * Y * np.cos(omega * t)
        wrenches[contact] = np.stack(
            [0.2 * fz * np.sin(2 * omega * t), -0.1 * fz, fz, cop_y * fz, -cop_x * fz,
             0.002 * fz * np.sin(omega * t)], axis=1,
        )  # fmt: skip
        cones[contact] = {"half_length": X, "half_width": Y, "mu": PLANNING["mu"], "friction": "pyramid"}
        true_cones[contact] = {
            "half_length": sole.half_length,
            "half_width": sole.half_width,
            "mu": sole.mu,
            "friction": "pyramid",
        }
    tau = 0.8 * robot.tau_max * np.sin(omega * t[:, None] + np.arange(robot.nv - 6)) if full else None
    ends = [*phases[1:], knots - 1]
    return Solution(
        robot=robot.name,
        t=t,
        q=q,
        v=v,
        a=a,
        wrenches=wrenches,
        active=active,
        tau=tau,
        phase_durations=[float(t[e] - t[s]) for s, e in zip(phases, ends, strict=True)],
        phase_knots=phases,
        cones=cones,
        true_cones=true_cones,
        scheme=scheme,
        dynamics="full" if full else "centroidal",
        stats={"status": "Solve_Succeeded", "success": True, "iterations": 12,
               "dual_infeasibility": float("nan")},  # fmt: skip
        problem="synthetic_sway",
        parameters={"knots": 3, "mu": PLANNING["mu"]},
        versions={"numpy": np.__version__},
        keyframes=[
            {
                "t": float(t[phases[1]]),
                "point": phases[1],
                "q": q[phases[1]].tolist(),
                "com": [None, 0.05, None],
                "frames": {"right_foot": [0.1, -0.085, None]},
                "posture": {"torso_1_joint": 0.1},
                "tolerance": 0.01,
            }
        ],
        footholds={"left_foot@0": [0.0, 0.085, 0.0], f"right_foot@{phases[2]}": [0.1, -0.085, 0.0]},
    )
