"""What the simulator says about the soles, from MuJoCo's own contact data.

Per time step and per sole (frames are the planner's: the sole frame is the pinocchio
contact frame, origin at the sole centre, z out of the ground):

* ``wrench``: the ground's wrench on the foot ``(fx, fy, fz, tx, ty, tz)`` (N, N m) in the
  sole frame at the sole centre, summed over the sole box's contact points. MuJoCo's
  ``mj_contactForce`` gives each point's force in the contact frame (rows of
  ``contact.frame``: normal first, the normal pointing from ``geom[0]`` to ``geom[1]``;
  the force acts on ``geom[1]`` and its opposite on ``geom[0]``); it is rotated to the
  world, moved from ``contact.pos`` to the sole centre and rotated into the sole frame;
* ``position`` (m, world) and ``rotation`` of the sole frame (from its MuJoCo site);
* ``points``: how many contact points carry a normal force (above 0.1% of the robot's
  weight), and ``line``: whether they are fewer than three or lie on one line (RMS
  distance to their best line < 1 mm), i.e. the contact degenerated to an edge or a
  corner;

and for the robot: base height (m), centre of mass (m, world), net contact wrench in the
world frame about the world origin.

**Side contacts** (:class:`SideContacts`): per step and per sole, a contact between the sole
box and a terrain block (a geom ``surface_NAME``, :func:`planner.environment.solid`) whose
normal, pointing out of the block, is more than :data:`SIDE_ANGLE_DEG` from the block's top
normal (the surface normal): a toe caught on a stair's riser, a heel on a stone's back face, a
sole's edge pressed against a block's side. The criterion is the normal, not where the point
lies: the normal is the direction of the force the block exerts, and a toe caught on a
riser's top edge has its contact point on the top face's border but a horizontal normal that
pushes the foot back; a sole standing on the top face, even over its edge, has the top
normal. Recorded: which surface (the one whose contacts push hardest, when two are touched at
once), the smallest ``contact.dist`` of its points (m, MuJoCo's sign: negative is
penetration) and the norm of their summed force on the sole (N).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from planner.constants import GRAVITY
from planner.sim.mjcf import SURFACE_PREFIX, SimModel

LINE_TOLERANCE = 1e-3  # m, RMS distance of contact points from a line that counts as "on it"
SIDE_ANGLE_DEG = 45.0  # deg, a contact normal this far from a block's top normal is on its side
NO_SIDE = (-1, np.nan, 0.0)  # a step without a side contact: no block, no distance (m), no force (N)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (faster than ``np.cross`` on a few vectors)."""
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


@dataclass
class Recording:
    """Time series of one simulation (one row per step).

    Attributes
    ----------
    t:
        (n,) time, s (negative during the settling period before the motion).
    wrench, position, rotation, points, line:
        ``{contact: (n, 6) | (n, 3) | (n, 3, 3) | (n,) int | (n,) bool}``, see module docstring.
    base_height, com, net_wrench:
        (n,) m, (n, 3) m, (n, 6) N and N m (world frame, about the world origin).
    joint_error:
        (n,) largest ``|q_ref - q|`` over the joints, rad or m.
    torque_ratio:
        (n, nj) ``|requested torque| / limit`` per actuated joint (pinocchio's ``v[6:]``
        order; above 1: MuJoCo clamped it to the limit).
    joints:
        Names of the actuated joints (columns of ``torque_ratio``).
    expected, active:
        ``{contact: (n, 6) | (n,) bool}`` the reference's wrench and contact activity at
        the same times (filled in by the tracking run).
    duration:
        Length of the tracked motion, s (the samples after it hold its last knot).
    expected_com:
        (n, 3) the reference's centre of mass at the same times (m, world), or ``None``.
    expected_rotation:
        ``{contact: (n, 3, 3)}`` the reference's sole rotation (world) at the same times: the
        planned contact frame, whose z axis is the surface normal where the sole stands.
    surfaces:
        Names of the terrain blocks in the scene (indices of ``side``).
    side, side_dist, side_force:
        ``{contact: (n,) int | (n,) | (n,)}`` the sole's side contact (see module docstring):
        the index in ``surfaces`` of the block it touches on a side (-1: none), the smallest
        ``contact.dist`` (m, negative: penetration; NaN without one) and the force (N).
    """

    t: np.ndarray
    wrench: dict[str, np.ndarray]
    position: dict[str, np.ndarray]
    rotation: dict[str, np.ndarray]
    points: dict[str, np.ndarray]
    line: dict[str, np.ndarray]
    base_height: np.ndarray
    com: np.ndarray
    net_wrench: np.ndarray
    joint_error: np.ndarray
    torque_ratio: np.ndarray
    joints: list[str] = field(default_factory=list)
    expected: dict[str, np.ndarray] = field(default_factory=dict)
    active: dict[str, np.ndarray] = field(default_factory=dict)
    duration: float = 0.0
    expected_com: np.ndarray | None = None
    expected_rotation: dict[str, np.ndarray] = field(default_factory=dict)
    surfaces: list[str] = field(default_factory=list)
    side: dict[str, np.ndarray] = field(default_factory=dict)
    side_dist: dict[str, np.ndarray] = field(default_factory=dict)
    side_force: dict[str, np.ndarray] = field(default_factory=dict)
    qpos: np.ndarray | None = None


def contact_forces(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(ncon, 6) force and torque of each active contact in the world frame (N, N m), acting on
    ``contact.geom[1]`` (its opposite on ``geom[0]``), from ``mj_contactForce``'s contact-frame
    values."""
    n = data.ncon
    forces = np.zeros((n, 6))
    for i in range(n):
        mujoco.mj_contactForce(model, data, i, forces[i])
    frames = data.contact.frame[:n].reshape(n, 3, 3)
    return np.concatenate(
        [np.einsum("nji,nj->ni", frames, forces[:, :3]), np.einsum("nji,nj->ni", frames, forces[:, 3:])],
        axis=1,
    )


class SideContacts:
    """Finds the side contacts (module docstring) of the sole geoms ``{contact: geom id}``
    with the terrain blocks of ``model``: geoms named :data:`SURFACE_PREFIX` + surface name,
    boxes whose local z axis is the surface normal, fixed to the world (their top normals
    are read once, from the model)."""

    def __init__(self, model: mujoco.MjModel, sole_geoms: dict[str, int]) -> None:
        blocks = [i for i in range(model.ngeom) if model.geom(i).name.startswith(SURFACE_PREFIX)]
        self.surfaces = [model.geom(i).name[len(SURFACE_PREFIX) :] for i in blocks]
        self.soles = list(sole_geoms)
        self._surface_of = np.full(model.ngeom, -1)
        self._surface_of[blocks] = np.arange(len(blocks))
        self._sole_of = np.full(model.ngeom, -1)
        self._sole_of[list(sole_geoms.values())] = np.arange(len(sole_geoms))
        self._top = np.full((len(blocks) + 1, 3), np.nan)  # the last row: no block (index -1)
        for k, geom in enumerate(blocks):
            rotation = np.zeros(9)
            mujoco.mju_quat2Mat(rotation, model.geom_quat[geom])
            self._top[k] = rotation[[2, 5, 8]]  # the block's z axis in the world (world body geom)
        self._cos = float(np.cos(np.radians(SIDE_ANGLE_DEG)))

    def measure(self, data: mujoco.MjData, world_force: np.ndarray) -> dict[str, tuple[int, float, float]]:
        """``{contact: (surface index, smallest contact.dist m, |force| N)}`` for the soles that
        touch a block's side now; ``world_force`` (ncon, 3) is :func:`contact_forces`' first
        three columns (force on ``geom[1]``, world frame)."""
        n = data.ncon
        if not n or not self.surfaces:
            return {}
        geoms = data.contact.geom[:n]
        surface = self._surface_of[geoms]
        block = surface.max(axis=1)  # -1: no block (blocks do not collide with one another)
        block_first = surface[:, 0] >= 0  # the contact normal points from geom[0] to geom[1]
        # cosine of the normal out of the block with its top normal (NaN without a block)
        cosine = np.einsum("ni,ni->n", data.contact.frame[:n, :3], self._top[block])
        side = np.where(block_first, cosine, -cosine) < self._cos
        if not side.any():
            return {}
        found: dict[str, dict[int, list[int]]] = {}  # {sole: {block: contact rows}}
        for row in np.flatnonzero(side):
            sole = self._sole_of[geoms[row, 1 if block_first[row] else 0]]
            if sole >= 0:
                found.setdefault(self.soles[sole], {}).setdefault(int(block[row]), []).append(row)
        return {
            name: max(
                (
                    (
                        b,
                        float(data.contact.dist[these].min()),
                        # one geom pair, one orientation: the norm of the sum is the sole's
                        float(np.linalg.norm(world_force[these].sum(axis=0))),
                    )
                    for b, these in per_block.items()
                ),
                key=lambda candidate: candidate[2],
            )
            for name, per_block in found.items()
        }


class Recorder:
    """Collects one row of a :class:`Recording` per call to :meth:`record`."""

    def __init__(self, sim: SimModel) -> None:
        self.sim = sim
        self._rows: list[tuple] = []
        self._sides = SideContacts(sim.model, sim.sole_geoms)

    def record(self, time: float, data: mujoco.MjData, joint_error: float, torque_ratio: np.ndarray) -> None:
        """Measure the current state of ``data`` (after ``mj_step``/``mj_forward``);
        ``torque_ratio`` (nj,) is each joint's requested torque over its limit."""
        sim, n = self.sim, data.ncon
        wrenches = contact_forces(sim.model, data)
        world_force, world_torque = wrenches[:, :3], wrenches[:, 3:]
        contact = data.contact
        geoms, positions = contact.geom[:n], contact.pos[:n]
        normals = contact.frame[:n, :3]
        pressed = np.einsum("ni,ni->n", normals, world_force) > 1e-3 * sim.robot.mass * GRAVITY
        poses, wrench, points, line = {}, {}, {}, {}
        net = np.zeros(6)
        site_xpos, site_xmat = data.site_xpos, data.site_xmat
        for name, site in sim.sole_sites.items():
            centre = site_xpos[site].copy()
            rotation = site_xmat[site].reshape(3, 3).copy()
            geom = sim.sole_geoms[name]
            sign = (geoms[:, 1] == geom).astype(float) - (geoms[:, 0] == geom)
            force = sign[:, None] * world_force
            arm = positions - centre
            total_force = force.sum(axis=0)
            total_torque = _cross(arm, force).sum(axis=0) + sign @ world_torque
            wrench[name] = np.concatenate([rotation.T @ total_force, rotation.T @ total_torque])
            loaded = arm[(sign != 0) & pressed] @ rotation
            points[name], line[name] = len(loaded), _on_a_line(loaded[:, :2])
            poses[name] = (centre, rotation)
            net[:3] += total_force
            net[3:] += total_torque + _cross(centre, total_force)
        self._rows.append(
            (
                time,
                wrench,
                poses,
                points,
                line,
                float(data.xpos[sim.root_body][2]),
                data.subtree_com[sim.root_body].copy(),
                net,
                joint_error,
                torque_ratio,
                self._sides.measure(data, world_force),
                data.qpos.copy(),
            )
        )

    def recording(self) -> Recording:
        """The rows recorded so far as arrays."""
        names = list(self.sim.sole_sites)
        rows = self._rows

        def per_sole(column: int, pick=lambda x: x) -> dict[str, np.ndarray]:
            return {n: np.array([pick(row[column][n]) for row in rows]) for n in names}

        return Recording(
            t=np.array([row[0] for row in rows]),
            wrench=per_sole(1),
            position=per_sole(2, lambda pose: pose[0]),
            rotation=per_sole(2, lambda pose: pose[1]),
            points=per_sole(3),
            line=per_sole(4),
            base_height=np.array([row[5] for row in rows]),
            com=np.array([row[6] for row in rows]),
            net_wrench=np.array([row[7] for row in rows]),
            joint_error=np.array([row[8] for row in rows]),
            torque_ratio=np.array([row[9] for row in rows]).reshape(len(rows), -1),
            joints=self.sim.robot.joint_names,
            surfaces=self._sides.surfaces,
            side={n: np.array([row[10].get(n, NO_SIDE)[0] for row in rows], dtype=int) for n in names},
            side_dist={n: np.array([row[10].get(n, NO_SIDE)[1] for row in rows]) for n in names},
            side_force={n: np.array([row[10].get(n, NO_SIDE)[2] for row in rows]) for n in names},
            qpos=np.array([row[11] for row in rows]),
        )


def _on_a_line(points: np.ndarray) -> bool:
    """Whether loaded contact points ((k, 2), sole frame) are fewer than 3 or collinear:
    the smaller principal spread (RMS distance to the best line) is below the tolerance."""
    if len(points) < 3:
        return True
    x, y = (points - points.mean(axis=0)).T
    a, b, c = x @ x / len(x), x @ y / len(x), y @ y / len(x)
    smallest = (a + c) / 2 - np.hypot((a - c) / 2, b)
    return bool(smallest < LINE_TOLERANCE**2)
