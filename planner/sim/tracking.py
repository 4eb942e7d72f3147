"""Joint-space tracking of a :class:`~planner.sim.reference.Reference` in MuJoCo.

Control law, per actuated joint ``j`` (pinocchio's ``v[6:]`` order; N m for revolute
joints), at every simulation step:

    tau_j = tau_ff_j(t) + kp_j (q_ref_j(t) - q_j) + kd_j (v_ref_j(t) - v_j)

``tau_ff + kp (q_ref - q) + kd v_ref`` is the actuator's control and ``-kd v`` its
velocity bias (see :mod:`planner.sim.mjcf`); MuJoCo clamps the sum to the URDF effort
limit and its ``implicitfast`` integrator treats the velocity term implicitly, so the
stiff gains below stay stable at a 1 ms step even on a light swinging foot.

Default gains (:func:`default_gains`): ``kp = effort limit / 0.05 rad`` (a 3 degree error
asks for the full torque; Talos: 2000 to 6000 N m/rad on legs, 20 to 1560 elsewhere) and
``kd = 2 sqrt(kp M_jj)`` with ``M_jj`` the joint's diagonal of the joint-space inertia
at the reference posture: critical damping of the joint's own subtree.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from planner.sim.measure import Recorder, Recording
from planner.sim.mjcf import SimModel
from planner.sim.reference import Reference
from robots.catalogue import Robot


@dataclass(frozen=True)
class Gains:
    """Joint PD gains, (nj,) each, pinocchio's ``v[6:]`` order: ``kp`` in N m/rad (N/m),
    ``kd`` in N m s/rad (N s/m)."""

    kp: np.ndarray
    kd: np.ndarray


def default_gains(robot: Robot, saturation: float = 0.05, damping_ratio: float = 1.0) -> Gains:
    """``kp = tau_max / saturation``, ``kd = 2 damping_ratio sqrt(kp M_jj(q0))``."""
    inertia = np.diag(pin.crba(robot.model, robot.model.createData(), robot.q0))[6:]
    kp = robot.tau_max / saturation
    return Gains(kp, 2 * damping_ratio * np.sqrt(kp * inertia))


def track(
    sim: SimModel,
    reference: Reference,
    gains: Gains | None = None,
    settle: float = 0.5,
    hold: float = 1.0,
    fall_fraction: float = 0.6,
) -> Recording:
    """Simulate the robot tracking ``reference``.

    The robot starts at rest in the first knot's configuration (soles as planned, on the
    floor), holds it for ``settle`` s (recorded with negative times) so that the contacts
    settle, tracks the motion (recorded times ``0`` to ``reference.duration``), then holds
    the last knot for ``hold`` s. The run stops early when the base height falls below
    ``fall_fraction`` of its initial value (the robot fell).

    Raises
    ------
    RuntimeError
        If MuJoCo's integration becomes unstable.
    """
    gains = gains or default_gains(sim.robot)
    state_map, robot = sim.state_map, sim.robot
    model = copy.copy(sim.model)
    model.actuator_biasprm[:, 2] = -gains.kd
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = state_map.to_mujoco(reference.q[0])
    mujoco.mj_forward(model, data)
    recorder = Recorder(sim)
    dt = model.opt.timestep
    start, limit = reference.t[0], robot.tau_max
    fall_height = fall_fraction * data.xpos[sim.root_body][2]
    for step in range(int(round((settle + reference.duration + hold) / dt))):
        time = step * dt - settle
        q_ref, v_ref, tau_ff = reference.sample(start + time)
        q, v = data.qpos[state_map.qpos_index], data.qvel[state_map.dof_index]
        command = tau_ff + gains.kp * (q_ref - q) + gains.kd * v_ref
        data.ctrl[:] = command
        mujoco.mj_step(model, data)
        if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            raise RuntimeError(f"MuJoCo became unstable at t = {time:.3f} s")
        ratio = float(np.max(np.abs(command - gains.kd * v) / limit))
        recorder.record(time, data, float(np.max(np.abs(q_ref - q))), ratio)
        if data.xpos[sim.root_body][2] < fall_height:
            break
    recording = recorder.recording()
    recording.expected = {c: reference.wrench(c, start + recording.t) for c in sim.soles}
    recording.active = {c: reference.is_active(c, start + recording.t) for c in sim.soles}
    recording.duration = reference.duration
    return recording
