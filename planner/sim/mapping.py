"""State conversion between pinocchio and MuJoCo for a free-floating robot.

pinocchio (the planner's convention)
    ``q = [p (3), quat (x y z w), joints]``: base position and orientation in the world;
    ``v = [v_lin (3), omega (3), joint rates]``: base linear velocity of the base origin and
    angular velocity, **both expressed in the base (local) frame**.

MuJoCo free joint
    ``qpos = [p (3), quat (w x y z), ...]``: same pose, quaternion scalar first;
    ``qvel = [v_lin (3), omega (3), ...]``: linear velocity of the body origin in the
    **world** frame, angular velocity in the **body (local)** frame.

Actuated joints are matched by name (the orders differ); every actuated joint must have
one coordinate (revolute or prismatic) in both models. Joint angles and rates are the
same numbers in both (MuJoCo's URDF import keeps the URDF axes and zero positions).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin


class StateMap:
    """Index maps from a pinocchio model with a free-flyer root to a MuJoCo model.

    Attributes
    ----------
    free_joint:
        MuJoCo id of the free joint (named ``root_joint``).
    qpos_index, dof_index:
        (nj,) indices in ``qpos`` / ``qvel`` of pinocchio's ``q[7:]`` / ``v[6:]``.
    """

    def __init__(self, pin_model: pin.Model, mj_model: mujoco.MjModel) -> None:
        self.nq, self.nv = pin_model.nq, pin_model.nv
        self.mj_nq, self.mj_nv = mj_model.nq, mj_model.nv
        self.free_joint = mj_model.joint("root_joint").id
        if mj_model.jnt_type[self.free_joint] != int(mujoco.mjtJoint.mjJNT_FREE):
            raise ValueError("MuJoCo joint 'root_joint' is not a free joint")
        self._qpos0 = mj_model.jnt_qposadr[self.free_joint]
        self._dof0 = mj_model.jnt_dofadr[self.free_joint]
        qpos_index, dof_index = [], []
        for joint in range(2, pin_model.njoints):
            name = pin_model.names[joint]
            if pin_model.joints[joint].nq != 1 or pin_model.joints[joint].nv != 1:
                raise ValueError(f"joint {name!r} has {pin_model.joints[joint].nq} coordinates")
            mj_joint = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if mj_joint < 0:
                raise ValueError(f"MuJoCo model has no joint {name!r}")
            if mj_model.jnt_type[mj_joint] not in (
                int(mujoco.mjtJoint.mjJNT_HINGE),
                int(mujoco.mjtJoint.mjJNT_SLIDE),
            ):
                raise ValueError(f"MuJoCo joint {name!r} is neither a hinge nor a slide")
            qpos_index.append(mj_model.jnt_qposadr[mj_joint])
            dof_index.append(mj_model.jnt_dofadr[mj_joint])
        if len(qpos_index) + 7 != self.mj_nq or len(dof_index) + 6 != self.mj_nv:
            raise ValueError("MuJoCo model has joints pinocchio's model does not have")
        self.qpos_index = np.array(qpos_index)
        self.dof_index = np.array(dof_index)

    def to_mujoco(self, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos, qvel)`` of a pinocchio state ``(q, v)`` (``v`` defaults to zero)."""
        q = np.asarray(q, dtype=float)
        v = np.zeros(self.nv) if v is None else np.asarray(v, dtype=float)
        qpos, qvel = np.zeros(self.mj_nq), np.zeros(self.mj_nv)
        x, y, z, w = q[3:7] / np.linalg.norm(q[3:7])
        rotation = pin.Quaternion(w, x, y, z).matrix()
        qpos[self._qpos0 : self._qpos0 + 7] = [*q[:3], w, x, y, z]
        qvel[self._dof0 : self._dof0 + 3] = rotation @ v[:3]
        qvel[self._dof0 + 3 : self._dof0 + 6] = v[3:6]
        qpos[self.qpos_index] = q[7:]
        qvel[self.dof_index] = v[6:]
        return qpos, qvel

    def from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio state ``(q, v)`` of a MuJoCo state ``(qpos, qvel)``."""
        base = qpos[self._qpos0 : self._qpos0 + 7]
        w, x, y, z = base[3:] / np.linalg.norm(base[3:])
        rotation = pin.Quaternion(w, x, y, z).matrix()
        twist = qvel[self._dof0 : self._dof0 + 6]
        q = np.concatenate([base[:3], [x, y, z, w], qpos[self.qpos_index]])
        v = np.concatenate([rotation.T @ twist[:3], twist[3:], qvel[self.dof_index]])
        return q, v
