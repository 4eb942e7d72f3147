"""MuJoCo model of a catalogued robot, built from the URDF its pinocchio model comes from.

The URDF is edited as text (XML) before MuJoCo reads it:

* ``package://`` and relative mesh paths become absolute paths;
* meshes MuJoCo cannot decode (e.g. COLLADA ``.dae``) are replaced by boxes: the
  bounding box of the vertices pinocchio (hpp-fcl/assimp) loaded from the same file;
* a link that moves (the root, or the child of a joint that is not fixed) without mass, as
  between the joints of a URDF's ball-like hip or ankle (example-robot-data's human), gets
  ``MASSLESS_MASS`` kg and ``MASSLESS_INERTIA`` kg m^2 (MuJoCo refuses a moving body of zero
  mass): 1e-8 kg, far below the 1e-6 to which the inertias are checked against pinocchio's;
* a ``<mujoco><compiler discardvisual="true" balanceinertia="true" strippath="false"
  fusestatic="false"/></mujoco>`` element keeps every link as its own body.

The compiled specification (:class:`mujoco.MjSpec`) is then edited:

* a free joint ``root_joint`` on the root link (world-frame pose, see :mod:`planner.sim.mapping`);
* joint damping, dry friction and armature set to zero: the planner's rigid-body model
  (``M a + b = S^T tau + J^T w``) has none, and the simulator is here to test contacts;
* every URDF geometry stops colliding (``contype = conaffinity = 0``); the only
  collisions are between a floor plane (``z = 0``) and one box per sole, of the true
  sole size (full size ``2X x 2Y``, 1 cm thick), whose bottom face is the sole rectangle.
  Each sole also gets a site named after its contact frame, at the sole centre;
* one actuator per actuated joint, in pinocchio's ``v[6:]`` order, gear 1, output torque
  ``clamp(ctrl - kd qdot, +-effort limit)`` (N m or N; ``forcerange`` from the URDF, and
  ``kd = 0`` here: a motor). The tracking controller sets ``kd`` (``actuator_biasprm[:, 2]
  = -kd``) so that the damping part of its PD is integrated implicitly and clamped
  together with the rest.

Integration: ``implicitfast`` (implicit in actuator and joint damping), step
``SimOptions.timestep``.

Contact model (see :class:`SimOptions`): ``condim = 3``, point contacts with Coulomb
friction and no torsional friction; box-plane collisions put the contact points at the
box corners, so the yaw torque comes from tangential corner forces, as in the CWC's
derivation. The friction cone is MuJoCo's **elliptic** cone, the exact Coulomb cone
``||f_t|| <= mu f_n`` at each point (MuJoCo's pyramidal cone is the inscribed pyramid
``|f_t1| + |f_t2| <= mu f_n``, smaller than the CWC's ``|fx|, |fy| <= mu fz``). Floor
and soles get the true friction coefficient (MuJoCo takes the larger of the two geoms'
values; the floor gets the smallest sole value).
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from planner import checks
from planner.contact import ContactSurface
from planner.environment import Surface, solid
from planner.errors import SimulationError
from planner.sim.mapping import StateMap
from robots import Robot

#: Mesh file types MuJoCo decodes without plugins.
MESH_SUFFIXES = (".stl", ".obj", ".msh")

COMPILER = (
    '<mujoco><compiler discardvisual="true" balanceinertia="true" strippath="false"'
    ' fusestatic="false"/></mujoco>'
)

MASSLESS_MASS = 1e-8  # kg, the mass MuJoCo simulates for a moving link the URDF gives none
MASSLESS_INERTIA = 1e-12  # kg m^2, its principal moments (1e-8 kg at 1 cm)

SOLE_THICKNESS = 0.01  # m, thickness of the sole boxes
SURFACE_PREFIX = "surface_"  # MuJoCo name of a terrain block's geom: prefix + surface name


@dataclass(frozen=True)
class SimOptions:
    """Simulation settings.

    Attributes
    ----------
    timestep:
        Integration step, s.
    solref:
        MuJoCo contact ``(timeconst, dampratio)``: 5 ms (must be >= 2 timesteps),
        critically damped.
    solimp:
        MuJoCo contact impedance ``(dmin, dmax, width, midpoint, power)``: 0.95 to 0.99
        over 1 mm of penetration. Standing Talos sinks by about a tenth of a millimetre.
    impratio:
        MuJoCo's ratio of the frictional to the normal constraint impedance. At MuJoCo's
        default 1 a contact below its friction limit still creeps: held for 1 s at a
        friction ratio of 0.5 of mu, ``talos_hand_support``'s right sole crept 6.1 mm.
        At 10 the creep is 10x smaller (0.65 mm) and a contact beyond the limit still
        slides: the Coulomb limit itself is unchanged.
    """

    timestep: float = 1e-3
    solref: tuple[float, float] = (0.005, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
    impratio: float = 10.0

    def __post_init__(self) -> None:
        """Each setting checked (a :class:`SimulationError` naming it): the timestep in [1e-5,
        0.01] s, ``solref`` a time constant of at least two timesteps and a positive damping
        ratio, ``solimp`` MuJoCo's ranges, ``impratio`` in [1, 100]."""
        step = checks.in_range("timestep", self.timestep, SimulationError, 1e-5, 0.01, note="s")
        timeconst, damping = checks.vector("solref", self.solref, 2, SimulationError)
        checks.in_range("solref[0]", timeconst, SimulationError, 2 * step, 1.0, note="s, >= 2 timesteps")
        checks.in_range("solref[1]", damping, SimulationError, 0.0, 100.0, low_open=True)
        dmin, dmax, width, midpoint, power = checks.vector("solimp", self.solimp, 5, SimulationError)
        for name, value in (("solimp[0]", dmin), ("solimp[1]", dmax), ("solimp[3]", midpoint)):
            checks.in_range(name, value, SimulationError, 0.0, 1.0, low_open=True)
        checks.in_range("solimp[2]", width, SimulationError, 0.0, 1.0, low_open=True, note="m")
        checks.in_range("solimp[4]", power, SimulationError, 1.0, 100.0)
        checks.in_range("impratio", self.impratio, SimulationError, 1.0, 100.0)


@dataclass(frozen=True)
class SimModel:
    """A compiled MuJoCo model of a robot and the indices that tie it to pinocchio.

    Attributes
    ----------
    robot:
        The catalogued robot (pinocchio side).
    model:
        The compiled :class:`mujoco.MjModel` (treat as read-only).
    soles:
        ``{contact: ContactSurface}`` the physical soles simulated (true sizes and mu).
    sole_geoms, sole_sites:
        ``{contact: id}`` of each sole's box geom and centre site.
    state_map:
        pinocchio <-> MuJoCo state conversion.
    options:
        The settings used.
    """

    robot: Robot
    model: mujoco.MjModel
    soles: dict[str, ContactSurface]
    sole_geoms: dict[str, int]
    sole_sites: dict[str, int]
    state_map: StateMap
    options: SimOptions

    @property
    def root_body(self) -> int:
        """MuJoCo id of the root link's body (the one with the free joint)."""
        return int(self.model.jnt_bodyid[self.state_map.free_joint])


def build_model(
    robot: Robot,
    options: SimOptions | None = None,
    soles: dict[str, ContactSurface] | None = None,
    surfaces: Iterable[Surface] = (),
) -> SimModel:
    """Compile the MuJoCo model of ``robot``.

    Parameters
    ----------
    robot:
        A catalogued robot (``robots.load(name)``).
    options:
        Simulation settings; defaults to :class:`SimOptions()`.
    soles:
        The physical soles, ``{contact: ContactSurface}`` (half sizes in m, true mu);
        defaults to the robot's feet. Frames must be frames of ``robot.model``.
    surfaces:
        Contact surfaces besides the floor (:class:`planner.environment.Surface`): each the box
        :func:`planner.environment.solid` (its top face the surface rectangle; a block down to the
        floor under treads, stones and ramps, a slab behind walls), a geom ``surface_NAME``.

    Raises
    ------
    ValueError
        If a mesh cannot be read by MuJoCo nor replaced by a box (the message names the
        file), or if MuJoCo's inertias differ from pinocchio's.
    """
    options = options or SimOptions()
    soles = {c: robot.contacts[c] for c in robot.feet} if soles is None else dict(soles)
    spec = mujoco.MjSpec.from_string(urdf_for_mujoco(robot))
    spec.option.timestep = options.timestep
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = options.impratio
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.first_body().add_freejoint(name="root_joint")
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 0, 0
    for joint in spec.joints:
        joint.damping = np.zeros(3)
        joint.frictionloss, joint.armature = 0.0, 0.0
    contact_params = {"condim": 3, "solref": list(options.solref), "solimp": list(options.solimp)}
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],
        friction=[min(s.mu for s in soles.values()), 0.0, 0.0],
        contype=0,
        conaffinity=1,
        **contact_params,
    )
    for surface in surfaces:
        block = solid(surface)
        quat = pin.Quaternion(block.rotation).coeffs()  # x y z w
        spec.worldbody.add_geom(
            name=SURFACE_PREFIX + surface.name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=block.half_sizes,
            pos=block.centre,
            quat=[quat[3], quat[0], quat[1], quat[2]],
            friction=[surface.mu, 0.0, 0.0],
            contype=0,
            conaffinity=1,
            rgba=[0.6, 0.6, 0.7, 1.0],
            **contact_params,
        )
    for name, sole in soles.items():
        frame = robot.model.frames[robot.frame_id(sole.frame)]
        body = spec.joint(robot.model.names[frame.parentJoint]).parent
        quat = pin.Quaternion(frame.placement.rotation).coeffs()  # x y z w
        wxyz = [quat[3], quat[0], quat[1], quat[2]]
        body.add_site(name=name, pos=frame.placement.translation, quat=wxyz)
        body.add_geom(
            name=f"{name}_sole",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[sole.half_length, sole.half_width, SOLE_THICKNESS / 2],
            pos=frame.placement.act(np.array([0.0, 0.0, SOLE_THICKNESS / 2])),
            quat=wxyz,
            friction=[sole.mu, 0.0, 0.0],
            contype=1,
            conaffinity=0,
            rgba=[0.9, 0.4, 0.1, 1.0],
            **contact_params,
        )
    for joint, effort in zip(robot.joint_names, robot.tau_max, strict=True):
        spec.add_actuator(
            name=joint,
            target=joint,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            forcerange=[-effort, effort],
            forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )
    model = spec.compile()
    sim = SimModel(
        robot=robot,
        model=model,
        soles=soles,
        sole_geoms={n: model.geom(f"{n}_sole").id for n in soles},
        sole_sites={n: model.site(n).id for n in soles},
        state_map=StateMap(robot.model, model),
        options=options,
    )
    _check_inertias(sim)
    return sim


def _check_inertias(sim: SimModel, tol: float = 1e-6) -> None:
    """Raise unless MuJoCo's masses and inertias are pinocchio's (to ``tol``).

    The one accepted difference is ``balanceinertia``'s repair of a link inertia that is
    physically impossible (principal moments violating ``A + B >= C``); it is reported
    with a warning naming the joints.
    """
    robot = sim.robot
    total = float(sim.model.body_mass.sum())
    if abs(total - robot.mass) > tol * robot.mass:
        raise ValueError(f"MuJoCo's mass of {robot.name} is {total} kg, pinocchio's {robot.mass} kg")
    repaired = []
    for joint, error in inertia_errors(sim).items():
        if error <= tol:
            continue
        moments = np.linalg.eigvalsh(robot.model.inertias[robot.model.getJointId(joint)].inertia)
        if moments[0] + moments[1] >= moments[2]:
            raise ValueError(
                f"MuJoCo's inertia of {robot.name} differs from pinocchio's by {error:.2e} at {joint}"
            )
        repaired.append(f"{joint} ({error:.1e})")
    if repaired:
        warnings.warn(
            f"{robot.name}: the URDF inertias of {', '.join(repaired)} violate the triangle "
            "inequality; MuJoCo (balanceinertia) simulates repaired ones",
            stacklevel=3,
        )


def urdf_for_mujoco(robot: Robot) -> str:
    """The robot's URDF as MuJoCo can read it: absolute mesh paths, boxes for unreadable
    meshes, and the ``<mujoco><compiler .../></mujoco>`` extension."""
    root = ET.parse(robot.urdf_path).getroot()
    _fix_locked_joints(root, robot.locked)
    _give_massless_links_a_trace(root)
    loaded = {
        str(Path(geom.meshPath).resolve()): geom
        for geometry_model in (robot.collision_model, robot.visual_model)
        for geom in geometry_model.geometryObjects
        if geom.meshPath
    }
    for element in (*root.iter("visual"), *root.iter("collision")):
        geometry = element.find("geometry")
        mesh = geometry.find("mesh") if geometry is not None else None
        if mesh is None:
            continue
        path = _resolve(mesh.get("filename", ""), robot.urdf_path.parent, robot.package_dirs)
        if path.suffix.lower() in MESH_SUFFIXES:
            mesh.set("filename", str(path))
            continue
        if str(path) not in loaded:
            raise ValueError(
                f"MuJoCo cannot read mesh {path} (type {path.suffix}) and pinocchio did not load "
                "it either, so it cannot be replaced by its bounding box"
            )
        _mesh_to_box(element, geometry, mesh, loaded[str(path)])
    root.insert(0, ET.fromstring(COMPILER))
    return ET.tostring(root, encoding="unicode")


def _fix_locked_joints(root: ET.Element, locked: dict[str, float]) -> None:
    """Turn the URDF joints a reduced model holds fixed into fixed joints at their angle.

    A revolute joint at angle q places its child at ``origin * Rot(axis, q)`` (a prismatic one
    at ``origin * Trans(axis q)``), which is what ``pin.buildReducedModel`` folds into the
    child's placement; the fixed joint takes that placement as its origin.
    """
    for joint in root.findall("joint"):
        name = joint.get("name")
        if name not in locked:
            continue
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        xyz = np.array([float(x) for x in origin.get("xyz", "0 0 0").split()])
        rpy = np.array([float(x) for x in origin.get("rpy", "0 0 0").split()])
        axis_element = joint.find("axis")
        axis_text = axis_element.get("xyz", "1 0 0") if axis_element is not None else "1 0 0"
        axis = np.array([float(x) for x in axis_text.split()])
        placement = pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)
        if joint.get("type") == "prismatic":
            motion = pin.SE3(np.eye(3), axis * locked[name])
        else:
            motion = pin.SE3(pin.exp3(axis / np.linalg.norm(axis) * locked[name]), np.zeros(3))
        placement = placement * motion
        origin.set("xyz", " ".join(f"{x:.17g}" for x in placement.translation))
        origin.set("rpy", " ".join(f"{x:.17g}" for x in pin.rpy.matrixToRpy(placement.rotation)))
        joint.set("type", "fixed")
        for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
            for child in joint.findall(tag):
                joint.remove(child)


def _give_massless_links_a_trace(root: ET.Element) -> None:
    """Give every moving link without mass (no ``<inertial>``, or a mass of 0) the inertial
    ``MASSLESS_MASS``, ``MASSLESS_INERTIA`` at its origin."""
    statics = {j.find("child").get("link") for j in root.findall("joint") if j.get("type") == "fixed"}
    for link in root.findall("link"):
        if link.get("name") in statics:
            continue
        inertial = link.find("inertial")
        mass = inertial.find("mass") if inertial is not None else None
        if mass is not None and float(mass.get("value", "0")) > 0:
            continue
        if inertial is not None:
            link.remove(inertial)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "mass", value=f"{MASSLESS_MASS:g}")
        moment = f"{MASSLESS_INERTIA:g}"
        ET.SubElement(inertial, "inertia", ixx=moment, iyy=moment, izz=moment, ixy="0", ixz="0", iyz="0")


def inertia_errors(sim: SimModel) -> dict[str, float]:
    """Per pinocchio joint, the difference between pinocchio's body inertia and MuJoCo's.

    pinocchio folds links attached by fixed joints into their parent joint's inertia;
    MuJoCo (``fusestatic="false"``) keeps them as bodies. Both are compared in the joint
    frame (= the MuJoCo body frame of the joint's child link) as the largest absolute
    difference of the 10 dynamic parameters (kg, kg m, kg m^2).
    """
    model, pin_model = sim.model, sim.robot.model
    owner = np.zeros(model.nbody, dtype=int)
    to_owner = [pin.SE3.Identity() for _ in range(model.nbody)]
    composite = {}
    for body in range(1, model.nbody):
        parent = model.body_parentid[body]
        if model.body_jntnum[body] > 0:
            owner[body] = body
        else:
            owner[body] = owner[parent]
            to_owner[body] = to_owner[parent] * _se3(model.body_quat[body], model.body_pos[body])
        principal = _se3(model.body_iquat[body], model.body_ipos[body])
        inertia = pin.Inertia(
            model.body_mass[body],
            principal.translation,
            principal.rotation @ np.diag(model.body_inertia[body]) @ principal.rotation.T,
        )
        lumped = to_owner[body].act(inertia)
        composite[owner[body]] = composite.get(owner[body], pin.Inertia.Zero()) + lumped
    errors = {}
    for joint in range(1, pin_model.njoints):
        mj_joint = sim.state_map.free_joint if joint == 1 else model.joint(pin_model.names[joint]).id
        mj_inertia = composite[int(model.jnt_bodyid[mj_joint])]
        difference = pin_model.inertias[joint].toDynamicParameters() - mj_inertia.toDynamicParameters()
        errors[pin_model.names[joint]] = float(np.abs(difference).max())
    return errors


def _se3(wxyz: np.ndarray, translation: np.ndarray) -> pin.SE3:
    w, x, y, z = wxyz
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), np.array(translation))


def _resolve(filename: str, urdf_dir: Path, package_dirs: tuple[Path, ...]) -> Path:
    """Absolute path of a URDF mesh reference (``package://``, ``file://`` or relative)."""
    if filename.startswith("package://"):
        relative = filename[len("package://") :]
        for directory in package_dirs:
            if (directory / relative).is_file():
                return (directory / relative).resolve()
        raise ValueError(f"mesh {filename} not found under {', '.join(map(str, package_dirs))}")
    path = Path(filename.removeprefix("file://"))
    path = path if path.is_absolute() else urdf_dir / path
    if not path.is_file():
        raise ValueError(f"mesh {filename} not found ({path})")
    return path.resolve()


def _mesh_to_box(
    element: ET.Element, geometry: ET.Element, mesh: ET.Element, loaded: pin.GeometryObject
) -> None:
    """Replace ``<mesh>`` in a URDF visual/collision element by the mesh's bounding box."""
    vertices = np.asarray(loaded.geometry.vertices())
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    origin = element.find("origin")
    if origin is None:
        origin = ET.SubElement(element, "origin")
    xyz = np.array([float(c) for c in origin.get("xyz", "0 0 0").split()])
    rpy = np.array([float(c) for c in origin.get("rpy", "0 0 0").split()])
    rotation = pin.rpy.rpyToMatrix(*rpy)
    origin.set("xyz", " ".join(f"{c:.9g}" for c in xyz + rotation @ ((lo + hi) / 2)))
    origin.set("rpy", " ".join(f"{c:.9g}" for c in rpy))
    geometry.remove(mesh)
    ET.SubElement(geometry, "box", size=" ".join(f"{c:.9g}" for c in np.maximum(hi - lo, 1e-4)))
