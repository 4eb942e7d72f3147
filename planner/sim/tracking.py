"""Tracking of a :class:`~planner.sim.reference.Reference` in MuJoCo: the run loop and
the joint PD controller (the whole-body QP controller is :mod:`planner.sim.qp_controller`).

A controller maps the pinocchio state ``(q, v)`` at reference time ``t`` to actuator
controls (nj,), pinocchio's ``v[6:]`` order; MuJoCo's actuator output is
``clamp(ctrl - damping * qdot, +-effort limit)`` (:mod:`planner.sim.mjcf`), so the
torque a controller *asks for* is ``ctrl - damping * qdot``: above the limit it is
clamped (recorded per joint as ``Recording.torque_ratio``).

Joint PD (:class:`JointPD`), per actuated joint ``j`` (N m for revolute joints):

    tau_j = tau_ff_j(t) + kp_j (q_ref_j(t) - q_j) + kd_j (v_ref_j(t) - v_j)

``tau_ff + kp (q_ref - q) + kd v_ref`` is the actuator's control and ``-kd v`` its
velocity bias; MuJoCo's ``implicitfast`` integrator treats the velocity term implicitly,
so the stiff gains below stay stable at a 1 ms step even on a light swinging foot.

Default gains (:func:`default_gains`): ``kp = effort limit / 0.05 rad`` (a 3 degree error
asks for the full torque; Talos: 2000 to 6000 N m/rad on legs, 20 to 1560 elsewhere) and
``kd = 2 sqrt(kp M_jj)`` with ``M_jj`` the joint's diagonal of the joint-space inertia
at the reference posture: critical damping of the joint's own subtree.

A push (:class:`Push`) is a constant force on the root link (the pelvis), applied at its
origin, world frame, during ``[start, start + duration)`` of the motion's clock.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np
import pinocchio as pin

from planner.sim.measure import Recorder, Recording
from planner.sim.mjcf import SimModel
from planner.sim.reference import Reference
from robots import Robot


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


class Controller(Protocol):
    """What :func:`track` needs of a controller (see the module docstring)."""

    name: str
    damping: np.ndarray

    def control(self, time: float, q: np.ndarray, v: np.ndarray) -> np.ndarray: ...


class JointPD:
    """Feedforward torques of the reference plus joint PD (the module docstring's law)."""

    name = "pd"

    def __init__(self, sim: SimModel, reference: Reference, gains: Gains | None = None) -> None:
        self.reference = reference
        self.gains = gains or default_gains(sim.robot)
        self.damping = self.gains.kd

    def control(self, time: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Actuator controls ``tau_ff + kp (q_ref - q) + kd v_ref`` (the ``-kd v`` part is
        MuJoCo's actuator bias)."""
        q_ref, v_ref, tau_ff = self.reference.sample(time)
        return tau_ff + self.gains.kp * (q_ref - q[7:]) + self.gains.kd * v_ref


@dataclass(frozen=True)
class Push:
    """A horizontal (or any) force on the pelvis: ``force`` (3,) N, world frame, at the root
    link's origin, from ``start`` (s, motion clock) for ``duration`` s."""

    force: np.ndarray
    start: float
    duration: float = 0.1


def track(
    sim: SimModel,
    reference: Reference,
    controller: Controller | None = None,
    settle: float = 0.5,
    hold: float = 1.0,
    fall_fraction: float = 0.6,
    push: Push | None = None,
) -> Recording:
    """Simulate the robot tracking ``reference``.

    The robot starts at rest in the first knot's configuration (soles as planned, on the
    floor), holds it for ``settle`` s (recorded with negative times) so that the contacts
    settle, tracks the motion (recorded times ``0`` to ``reference.duration``), then holds
    the last knot for ``hold`` s. The run stops early when the base height falls below
    ``fall_fraction`` of its initial value (the robot fell). ``controller`` defaults to
    :class:`JointPD` with :func:`default_gains`; ``push`` is applied to the root link.

    Raises
    ------
    RuntimeError
        If MuJoCo's integration becomes unstable.
    """
    controller = controller or JointPD(sim, reference)
    state_map, robot = sim.state_map, sim.robot
    model = copy.copy(sim.model)
    model.actuator_biasprm[:, 2] = -controller.damping
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = state_map.to_mujoco(reference.q[0])
    mujoco.mj_forward(model, data)
    recorder = Recorder(sim)
    dt = model.opt.timestep
    start, limit = reference.t[0], robot.tau_max
    fall_height = fall_fraction * data.xpos[sim.root_body][2]
    for step in range(int(round((settle + reference.duration + hold) / dt))):
        time = step * dt - settle
        q, v = state_map.from_mujoco(data.qpos, data.qvel)
        command = controller.control(start + time, q, v)
        data.ctrl[:] = command
        pushed = push is not None and push.start <= time < push.start + push.duration
        data.xfrc_applied[sim.root_body, :3] = push.force if pushed else 0.0
        mujoco.mj_step(model, data)
        if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            raise RuntimeError(f"MuJoCo became unstable at t = {time:.3f} s")
        q_ref = reference.sample(start + time)[0]
        ratio = np.abs(command - controller.damping * v[6:]) / limit
        recorder.record(time, data, float(np.max(np.abs(q_ref - q[7:]))), ratio)
        if data.xpos[sim.root_body][2] < fall_height:
            break
    recording = recorder.recording()
    recording.expected = {c: reference.wrench(c, start + recording.t) for c in sim.soles}
    recording.active = {c: reference.is_active(c, start + recording.t) for c in sim.soles}
    recording.duration = reference.duration
    model, planned = robot.model, robot.model.createData()
    frames = {c: model.getFrameId(robot.contacts[c].frame) for c in sim.soles}
    planned_com, planned_rotation = [], {c: [] for c in sim.soles}
    for q in reference.q:
        planned_com.append(pin.centerOfMass(model, planned, q).copy())
        pin.updateFramePlacements(model, planned)
        for c, frame in frames.items():
            planned_rotation[c].append(planned.oMf[frame].rotation.copy())
    planned_com = np.array(planned_com)
    times = np.clip(start + recording.t, reference.t[0], reference.t[-1])
    recording.expected_com = np.stack([np.interp(times, reference.t, planned_com[:, i]) for i in range(3)], 1)
    nearest = np.clip(np.searchsorted(reference.t, times), 0, len(reference.t) - 1)
    recording.expected_rotation = {c: np.array(rot)[nearest] for c, rot in planned_rotation.items()}
    return recording
