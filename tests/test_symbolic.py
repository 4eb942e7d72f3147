"""planner.symbolic against pinocchio's numeric algorithms (the oracle).

Every catalogued robot and a few synthetic models (every supported joint kind, a random
humanoid, a fixed-base manipulator) on random states. Functions are built once per model
(module-scoped fixtures) and evaluated numerically. Run with ``-s`` to see the worst
error of each function.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import robots
from planner.symbolic import SymbolicModel
from planner.symbolic.joints import _EXP_THETA2_MAX, _LOG_SIN2_MAX, exp6, log6

N_STATES = 20
TOL = 1e-9  # value errors, relative to max(1, |expected|)
FD_STEP, FD_TOL = 1e-6, 1e-6  # central finite differences
REFERENCES = (pin.LOCAL, pin.LOCAL_WORLD_ALIGNED)

_worst: dict[str, float] = {}


def check(name: str, actual: ca.DM | np.ndarray, expected: np.ndarray, tol: float = TOL) -> None:
    """Assert ``actual`` equals ``expected`` to ``tol`` relative to max(1, |expected|)."""
    actual = np.asarray(actual.full() if isinstance(actual, ca.DM) else actual)
    expected = np.asarray(expected)
    actual = actual.reshape(expected.shape)
    error = float(np.abs(actual - expected).max() / max(1.0, np.abs(expected).max()))
    _worst[name] = max(_worst.get(name, 0.0), error)
    assert error <= tol, f"{name}: error {error:.2e} > {tol:.0e}"


@pytest.fixture(scope="module", autouse=True)
def report_worst_errors():
    yield
    width = max(map(len, _worst), default=0)
    print("\nworst error vs pinocchio (relative to max(1, |value|)):")
    for name, error in sorted(_worst.items()):
        print(f"  {name:<{width}}  {error:.1e}")


# -- models ----------------------------------------------------------------------------


def _random_placement(rng: np.random.Generator) -> pin.SE3:
    quat = rng.normal(size=4)
    rotation = pin.Quaternion(*(quat / np.linalg.norm(quat))).matrix()  # (w, x, y, z)
    return pin.SE3(rotation, 0.3 * rng.normal(size=3))


def _random_inertia(rng: np.random.Generator) -> pin.Inertia:
    A = rng.normal(size=(3, 3))
    return pin.Inertia(rng.uniform(0.5, 3.0), 0.1 * rng.normal(size=3), 0.1 * (A @ A.T + np.eye(3)))


def all_joint_kinds() -> pin.Model:
    """A free-flying tree with every supported joint kind, random placements, inertias,
    frames and a tilted gravity."""
    rng = np.random.default_rng(0)
    axis = np.array([0.0, 0.6, 0.8])
    kinds = [
        pin.JointModelFreeFlyer(),
        pin.JointModelRX(),
        pin.JointModelRY(),
        pin.JointModelRZ(),
        pin.JointModelRevoluteUnaligned(*axis),
        pin.JointModelRUBX(),
        pin.JointModelRUBY(),
        pin.JointModelRUBZ(),
        pin.JointModelRevoluteUnboundedUnaligned(),  # pinocchio's Python sets no axis
        pin.JointModelPX(),
        pin.JointModelPY(),
        pin.JointModelPZ(),
        pin.JointModelPrismaticUnaligned(*axis[::-1]),
    ]
    model = pin.Model()
    model.name = "all_joint_kinds"
    model.gravity = pin.Motion(np.array([1.0, -2.0, -9.81, 0.0, 0.0, 0.0]))
    chain = [0]  # the universe, then the last joint added and its ancestors
    for k, jmodel in enumerate(kinds):
        if k > 1:  # climb 0-2 levels below the root: a tree in the depth-first order
            chain = chain[: max(2, len(chain) - int(rng.integers(0, 3)))]  # pinocchio assumes
        jid = model.addJoint(chain[-1], jmodel, _random_placement(rng), f"j{k}")
        chain.append(jid)
        model.appendBodyToJoint(jid, _random_inertia(rng), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"f{k}", jid, _random_placement(rng), pin.FrameType.OP_FRAME))
    model.lowerPositionLimit = np.full(model.nq, -2.0)
    model.upperPositionLimit = np.full(model.nq, 2.0)
    return model


SYNTHETIC = {
    "all_joint_kinds": all_joint_kinds,
    "humanoid_random": pin.buildSampleModelHumanoidRandom,
    "manipulator": pin.buildSampleModelManipulator,
}


@dataclass
class Case:
    name: str
    model: pin.Model
    sm: SymbolicModel
    states: list[dict[str, np.ndarray]]
    frames: list[str]  # a sample of frames not fixed to the universe
    contact_frames: tuple[str, ...]  # the first two share a parent joint when possible

    @property
    def data(self) -> pin.Data:
        return self.model.createData()


def _states(model: pin.Model, rng: np.random.Generator) -> list[dict[str, np.ndarray]]:
    lo = np.maximum(model.lowerPositionLimit, -2.0)
    hi = np.minimum(model.upperPositionLimit, 2.0)
    pin.seed(int(rng.integers(1 << 30)))
    return [
        {
            "q": pin.randomConfiguration(model, lo, hi),
            "q1": pin.randomConfiguration(model, lo, hi),
            "v": rng.normal(size=model.nv),
            "a": rng.normal(size=model.nv),
            "dq": rng.normal(size=model.nv),
            "w": 50 * rng.normal(size=(3, 6)),
        }
        for _ in range(N_STATES)
    ]


@pytest.fixture(scope="module", params=[*robots.available(), *SYNTHETIC])
def case(request) -> Case:
    name = request.param
    model = SYNTHETIC[name]() if name in SYNTHETIC else robots.load(name).model
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    moving = [f.name for f in model.frames if f.parentJoint > 0]
    last = moving[-1]

    def parent(frame: str) -> int:
        return model.frames[model.getFrameId(frame)].parentJoint

    siblings = [f for f in moving if f != last and parent(f) == parent(last)]
    others = [f for f in moving if f != last and f not in siblings]
    contact = (last, *siblings[:1], str(rng.choice(others)))
    frames = sorted({last, *rng.choice(moving, size=min(8, len(moving)), replace=False)})
    return Case(name, model, SymbolicModel(model), _states(model, rng), frames, contact)


def _fext(model: pin.Model, frames: tuple[str, ...], wrenches: np.ndarray) -> list[pin.Force]:
    """Per-joint external forces (joint frames) of wrenches given in frames."""
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for frame, w in zip(frames, wrenches, strict=False):
        fr = model.frames[model.getFrameId(frame)]
        fext[fr.parentJoint] += fr.placement.act(pin.Force(w))
    return fext


# -- values ----------------------------------------------------------------------------


def test_integrate_difference(case: Case) -> None:
    sm, model = case.sm, case.model
    free_flyer = model.joints[1].shortname() == "JointModelFreeFlyer"
    for s in case.states:
        check("integrate", sm.integrate(s["q"], s["dq"]), pin.integrate(model, s["q"], s["dq"]))
        if free_flyer:  # a base rotation beyond pi: the quaternion keeps the input's hemisphere
            dq = s["dq"].copy()
            dq[3:6] *= 4.0 / np.linalg.norm(dq[3:6])
            check("integrate", sm.integrate(s["q"], dq), pin.integrate(model, s["q"], dq))
        check("integrate", sm.integrate(s["q"], 0 * s["dq"]), s["q"])
        dq = sm.difference(s["q"], s["q1"])
        check("difference", dq, pin.difference(model, s["q"], s["q1"]))
        roundtrip = sm.integrate(s["q"], dq)
        check("difference", sm.difference(s["q1"], roundtrip), np.zeros(model.nv))


def test_frame_placement(case: Case) -> None:
    data = case.data
    for s in case.states:
        pin.framesForwardKinematics(case.model, data, s["q"])
        for frame in case.sm.frame_names:
            position, rotation = case.sm.frame_placement(frame)(s["q"])
            oMf = data.oMf[case.model.getFrameId(frame)]
            check("frame_placement", position, oMf.translation)
            check("frame_placement", rotation, oMf.rotation)


def test_frame_velocity_acceleration_jacobian(case: Case) -> None:
    model, sm, data = case.model, case.sm, case.data
    for s in case.states:
        q, v, a = s["q"], s["v"], s["a"]
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        for frame in case.frames:
            fid = model.getFrameId(frame)
            for ref in REFERENCES:
                expected = pin.getFrameVelocity(model, data, fid, ref).vector
                check("frame_velocity", sm.frame_velocity(frame, ref)(q, v), expected)
                expected = pin.getFrameAcceleration(model, data, fid, ref).vector
                check("frame_acceleration", sm.frame_acceleration(frame, ref)(q, v, a), expected)
                expected = pin.computeFrameJacobian(model, model.createData(), q, fid, ref)
                check("frame_jacobian", sm.frame_jacobian(frame, ref)(q), expected)


def test_centroidal(case: Case) -> None:
    model, sm, data = case.model, case.sm, case.data
    for s in case.states:
        q, v, a = s["q"], s["v"], s["a"]
        check("com", sm.com(q), pin.centerOfMass(model, data, q))
        hg = pin.computeCentroidalMomentum(model, data, q, v).vector
        check("centroidal_momentum", sm.centroidal_momentum(q, v), hg)
        check("centroidal_map", sm.centroidal_map(q), pin.computeCentroidalMap(model, data, q))
        dhg = pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a).vector
        check("centroidal_momentum_rate", sm.centroidal_momentum_rate(q, v, a), dhg)


def test_dynamics(case: Case) -> None:
    model, sm, data = case.model, case.sm, case.data
    rnea_w = sm.rnea_with_wrenches(case.contact_frames)
    for s in case.states:
        q, v, a, w = s["q"], s["v"], s["a"], s["w"]
        check("rnea", sm.rnea(q, v, a), pin.rnea(model, data, q, v, a))
        fext = _fext(model, case.contact_frames, w)
        check(
            "rnea_with_wrenches",
            rnea_w(q, v, a, *w[: len(case.contact_frames)]),
            pin.rnea(model, data, q, v, a, fext),
        )
        check("mass_matrix", sm.mass_matrix(q), pin.crba(model, data, q))
        check("nonlinear_effects", sm.nonlinear_effects(q, v), pin.nonLinearEffects(model, data, q, v))


# -- derivatives -----------------------------------------------------------------------


def _tangent_jacobians(sm: SymbolicModel, f: ca.Function) -> ca.Function:
    """``(q, dq, other inputs of f) -> d vec(out)/d dq`` of ``f(integrate(q, dq), ...)`` for
    each output of ``f``; evaluated at dq = 0 it is the Jacobian in the tangent space."""
    q, dq = ca.SX.sym("q", sm.nq), ca.SX.sym("dq", sm.nv)
    others = [ca.SX.sym(f"x{k}", *f.size_in(k)) for k in range(1, f.n_in())]
    outputs = f.call([sm.integrate(q, dq), *others])
    return ca.Function("J", [q, dq, *others], [ca.jacobian(ca.vec(o), dq) for o in outputs])


def _fd_tangent(model: pin.Model, g, q: np.ndarray, *others: np.ndarray) -> np.ndarray:
    """Central differences of ``g(q, *others)`` (flat) along the tangent directions at ``q``."""
    columns = []
    for i in range(model.nv):
        e = np.zeros(model.nv)
        e[i] = FD_STEP
        plus, minus = pin.integrate(model, q, e), pin.integrate(model, q, -e)
        columns.append((g(plus, *others) - g(minus, *others)) / (2 * FD_STEP))
    return np.stack(columns, axis=1)


def test_rnea_derivatives(case: Case) -> None:
    """Jacobians of rnea (with wrenches) w.r.t. (q in the tangent space, v, a) against
    pin.computeRNEADerivatives."""
    model, sm, data = case.model, case.sm, case.data
    frames = case.contact_frames
    rnea_w = sm.rnea_with_wrenches(frames)
    q = ca.SX.sym("q", sm.nq)
    dq, v, a = (ca.SX.sym(name, sm.nv) for name in ("dq", "v", "a"))
    ws = [ca.SX.sym(f"w{k}", 6) for k in range(len(frames))]
    tau = rnea_w(sm.integrate(q, dq), v, a, *ws)
    jac = ca.Function("J", [q, dq, v, a, *ws], [ca.jacobian(tau, x) for x in (dq, v, a)])
    for s in case.states[:5]:
        w = s["w"][: len(frames)]
        expected = pin.computeRNEADerivatives(model, data, s["q"], s["v"], s["a"], _fext(model, frames, w))
        for name, actual, exp in zip(
            ("dq", "dv", "da"), jac(s["q"], 0 * s["dq"], s["v"], s["a"], *w), expected, strict=True
        ):
            check(f"d rnea_with_wrenches / {name}", actual, exp)


def test_frame_jacobian_is_placement_derivative(case: Case) -> None:
    """d position / d dq = J_LWA linear rows; R^T dR / d dq = [J_LOCAL angular rows]x."""
    model, sm = case.model, case.sm
    for frame in case.frames[:3]:
        q, dq, R0 = ca.SX.sym("q", sm.nq), ca.SX.sym("dq", sm.nv), ca.SX.sym("R0", 3, 3)
        position, rotation = sm.frame_placement(frame)(sm.integrate(q, dq))
        E = R0.T @ rotation
        omega = ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]) / 2
        jac = ca.Function("J", [q, dq, R0], [ca.jacobian(position, dq), ca.jacobian(omega, dq)])
        for s in case.states[:5]:
            _, rot = sm.frame_placement(frame)(s["q"])
            linear, angular = jac(s["q"], 0 * s["dq"], rot)
            fid = model.getFrameId(frame)
            data = model.createData()
            lwa = pin.computeFrameJacobian(model, data, s["q"], fid, pin.LOCAL_WORLD_ALIGNED)
            local = pin.computeFrameJacobian(model, data, s["q"], fid, pin.LOCAL)
            check("frame_jacobian vs d placement", linear, lwa[:3])
            check("frame_jacobian vs d placement", angular, local[3:])


def test_lie_group_derivatives(case: Case) -> None:
    """Jacobians of integrate/difference against pin.dIntegrate / pin.dDifference."""
    model, sm = case.model, case.sm
    q0, q1 = ca.SX.sym("q0", sm.nq), ca.SX.sym("q1", sm.nq)
    v, d = ca.SX.sym("v", sm.nv), ca.SX.sym("d", sm.nv)
    d_integrate = ca.jacobian(sm.difference(sm.integrate(q0, v), sm.integrate(q0, v + d)), d)
    d_difference = [
        ca.jacobian(sm.difference(sm.integrate(q0, d), q1), d),
        ca.jacobian(sm.difference(q0, sm.integrate(q1, d)), d),
    ]
    jac = ca.Function("J", [q0, q1, v, d], [d_integrate, *d_difference])
    for s in case.states[:5]:
        q, p, dq = s["q"], s["q1"], s["dq"]
        actual = jac(q, p, dq, np.zeros(model.nv))
        check("d integrate / d v", actual[0], pin.dIntegrate(model, q, dq, pin.ARG1))
        check("d difference / d q0", actual[1], pin.dDifference(model, q, p, pin.ARG0))
        check("d difference / d q1", actual[2], pin.dDifference(model, q, p, pin.ARG1))


def test_tangent_jacobians_vs_finite_differences(case: Case) -> None:
    """CasADi Jacobians through integrate against central differences of pinocchio."""
    model, sm = case.model, case.sm
    data = case.data
    frame = case.frames[-1]
    fid = model.getFrameId(frame)
    lwa = pin.LOCAL_WORLD_ALIGNED

    def placement(q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(model, data, q)
        oMf = data.oMf[fid]
        return np.concatenate([oMf.translation, oMf.rotation.ravel(order="F")])

    def velocity(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(model, data, q, v)
        return pin.getFrameVelocity(model, data, fid, lwa).vector

    def momentum(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return pin.computeCentroidalMomentum(model, data, q, v).vector

    oracles = {  # name: (Function, pinocchio, takes v)
        "com": (sm.com, lambda q: pin.centerOfMass(model, data, q), False),
        "frame_placement": (sm.frame_placement(frame), placement, False),
        "frame_velocity": (sm.frame_velocity(frame, lwa), velocity, True),
        "centroidal_momentum": (sm.centroidal_momentum, momentum, True),
    }
    for name, (f, g, takes_v) in oracles.items():
        jacobians = _tangent_jacobians(sm, f)
        for s in case.states[:2]:
            q, v = s["q"], s["v"]
            others = (v,) if takes_v else ()
            actual = np.vstack([J.full() for J in jacobians.call([q, np.zeros(model.nv), *others])])
            expected = _fd_tangent(model, g, q, *others)
            check(f"d {name} / dq (FD)", actual, expected, FD_TOL)


# -- SE(3) exp/log branches ------------------------------------------------------------


@pytest.mark.parametrize(
    "theta",
    [
        0.0,
        1e-9,
        1e-4,
        0.3,
        *np.sqrt(_EXP_THETA2_MAX) * np.array([1 - 1e-9, 1 + 1e-9]),
        1.0,
        3.0,
        np.pi - 1e-6,
        np.pi + 1e-3,
        5.0,
    ],
)
def test_exp6_log6(theta: float) -> None:
    """Values against pin.exp6/log6 across the series/closed-form bounds; Jacobians and
    Hessians finite and continuous across the bounds."""
    rng = np.random.default_rng(1)
    axis = rng.normal(size=3)
    nu = np.concatenate([rng.normal(size=3), theta * axis / np.linalg.norm(axis)])
    x = ca.SX.sym("x", 6)
    translation, quat = exp6(x)
    weights = rng.normal(size=7)
    out = ca.vertcat(translation, quat)
    f = ca.Function("f", [x], [out, ca.hessian(ca.dot(weights, out), x)[0]])
    value, hessian = f(nu)
    M = pin.exp6(pin.Motion(nu))
    check("exp6", value[:3], M.translation)
    check("exp6", pin.Quaternion(*np.roll(value.full().ravel()[3:], 1)).matrix(), M.rotation)
    assert np.isfinite(hessian.full()).all()
    if theta < np.pi:  # log6 takes angles in [0, pi]
        p, quat = ca.SX.sym("p", 3), ca.SX.sym("quat", 4)
        g = ca.Function(
            "g", [p, quat], [log6(p, quat), ca.hessian(ca.dot(weights[:6], log6(p, quat)), quat)[0]]
        )
        xyzw = pin.Quaternion(M.rotation).coeffs()
        logged, hessian = g(M.translation, xyzw)
        check("log6", logged, nu)
        assert np.isfinite(hessian.full()).all()


def test_series_bounds_are_seamless() -> None:
    """Both sides of each series bound give the same value, Jacobian and Hessian."""
    rng = np.random.default_rng(2)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    x = ca.SX.sym("x", 6)
    out = ca.vertcat(*exp6(x))
    weights = rng.normal(size=7)
    f = ca.Function("f", [x], [out, ca.jacobian(out, x), ca.hessian(ca.dot(weights, out), x)[0]])
    v = rng.normal(size=3)
    below, above = (
        f(np.concatenate([v, np.sqrt(_EXP_THETA2_MAX * (1 + e)) * axis])) for e in (-1e-12, 1e-12)
    )
    for b, a in zip(below, above, strict=True):
        check("exp6 bound", a, b.full(), 1e-11)
    p, quat = ca.SX.sym("p", 3), ca.SX.sym("quat", 4)
    out = log6(p, quat)
    g = ca.Function(
        "g", [p, quat], [out, ca.jacobian(out, quat), ca.hessian(ca.dot(weights[:6], out), quat)[0]]
    )
    below, above = (
        g(
            v,
            np.append(np.sqrt(_LOG_SIN2_MAX * (1 + e)) * axis, np.sqrt(1 - _LOG_SIN2_MAX * (1 + e))),
        )
        for e in (-1e-12, 1e-12)
    )
    for b, a in zip(below, above, strict=True):
        check("log6 bound", a, b.full(), 1e-11)


# -- errors ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "jmodel",
    [
        pin.JointModelSpherical(),
        pin.JointModelSphericalZYX(),
        pin.JointModelPlanar(),
        pin.JointModelTranslation(),
        pin.JointModelHX(),
    ],
    ids=lambda j: j.shortname(),
)
def test_unsupported_joint(jmodel: pin.JointModel) -> None:
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.addJoint(root, jmodel, pin.SE3.Identity(), "shoulder")
    with pytest.raises(ValueError, match=f"'shoulder' is a {jmodel.shortname()}"):
        SymbolicModel(model)


def test_bad_arguments() -> None:
    sm = SymbolicModel(pin.buildSampleModelManipulator())
    with pytest.raises(ValueError, match="no frame 'nope'"):
        sm.frame_placement("nope")
    with pytest.raises(ValueError, match="reference"):
        sm.frame_velocity(sm.frame_names[-1], pin.WORLD)
    with pytest.raises(ValueError, match="universe"):
        sm.rnea_with_wrenches(("universe",))
    with pytest.raises(ValueError, match="repeated"):
        sm.rnea_with_wrenches((sm.frame_names[-1],) * 2)


def test_functions_are_cached() -> None:
    sm = SymbolicModel(pin.buildSampleModelManipulator())
    frame = sm.frame_names[-1]
    assert sm.frame_jacobian(frame) is sm.frame_jacobian(frame, reference=pin.LOCAL)
    assert sm.rnea is sm.rnea
    assert sm.rnea_with_wrenches((frame,)) is sm.rnea_with_wrenches((frame,))
