"""Hand contacts: the Talos hand pads, talos_hand_support with and without the hand,
friction per surface, swing clearance above surfaces, named errors."""

from __future__ import annotations

import dataclasses
import types

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

import planner
import problems
import robots
from planner import verification
from planner.clearance import (
    CLEARANCE_DEPTH,
    CLEARANCE_EDGE,
    CLEARANCE_TOLERANCE,
    clearance,
    clearance_margin,
)
from planner.contact import ContactSurface, cone_from_spec
from planner.environment import Environment, Surface
from planner.errors import ContactError, RobotError
from planner.nlp import NLP
from planner.problem import Problem

TALOS = robots.load("talos")
HANDS = ("left_hand", "right_hand")


# ------------------------------------------------------------------ the hand pads
@pytest.mark.parametrize("hand", HANDS)
def test_hand_pad_is_the_end_face_of_the_hand(hand):
    """Against the collision meshes placed by pinocchio in the world (q0): no point of the hand
    is beyond the pad's plane, the lowest ones are on it, and the pad's corners lie in the
    convex hull of those (the fingertips' ends)."""
    model, geometry = TALOS.model, TALOS.collision_model
    data, gdata = model.createData(), geometry.createData()
    pin.forwardKinematics(model, data, TALOS.q0)
    pin.updateFramePlacements(model, data)
    pin.updateGeometryPlacements(model, data, geometry, gdata)
    pad = TALOS.contacts[hand]
    oMc = data.oMf[TALOS.frame_id(pad.frame)]
    joint = model.frames[TALOS.frame_id(pad.frame)].parentJoint
    local = []
    for i, geom in enumerate(geometry.geometryObjects):
        if geom.parentJoint == joint and hasattr(geom.geometry, "vertices"):
            oMg = gdata.oMg[i]
            world = np.asarray(geom.geometry.vertices()) @ oMg.rotation.T + oMg.translation
            local.append((world - oMc.translation) @ oMc.rotation)
    points = np.vstack(local)
    assert points[:, 2].min() == pytest.approx(0.0, abs=1e-9)  # nothing through the surface
    face = points[points[:, 2] < 3e-3, :2]
    hull = ConvexHull(face)
    corners = np.array(pad.corners())
    assert np.all(hull.equations[:, :2] @ corners.T + hull.equations[:, 2:] <= 1e-9)
    assert np.any(hull.equations[:, :2] @ (1.02 * corners).T + hull.equations[:, 2:] > 0)  # largest
    # the normal points from the surface back up the arm: the wrist F/T flange is above the pad
    flange = oMc.actInv(data.oMf[TALOS.frame_id(f"wrist_{hand.split('_')[0]}_ft_tool_link")])
    assert flange.translation[2] > 0.1 and np.linalg.norm(flange.translation[:2]) < 0.03
    assert pad.kind == "hand" and 0 < pad.mu


def test_feet_and_hands():
    assert TALOS.feet == ["left_foot", "right_foot"]
    assert [c for c in TALOS.contacts if c not in TALOS.feet] == list(HANDS)


def test_point_contact_has_a_point_cone():
    point = ContactSurface("right_hand", 0, 0, 0.5, kind="hand")
    cone = point.cone(0.9)
    assert point.is_point and cone.is_point
    assert cone.contains([1.0, -2.0, 10.0, 0, 0, 0]) and not cone.contains([0, 0, 10.0, 0.01, 0, 0])


# ------------------------------------------------------------------ hand support
@pytest.fixture(scope="module")
def with_hand():
    return planner.solve(problems.build("talos_hand_support"), verbose=False)


@pytest.fixture(scope="module")
def without_hand():
    return planner.solve(problems.build("talos_hand_support", use_hand=False), verbose=False)


def _placement(solution, contact, k):
    data = TALOS.model.createData()
    pin.framesForwardKinematics(TALOS.model, data, solution.q[k])
    return data.oMf[TALOS.frame_id(TALOS.contacts[contact].frame)]


def _static_lp(solution, contacts, k, com_xy=None):
    """Static equilibrium at point k, an LP over corner forces in the planning friction pyramids
    at the contacts' placements (pinocchio FK of the solved q): with ``com_xy`` (world, m),
    whether the contacts can hold the robot's weight with its CoM there; without, the largest
    CoM x they can hold (m), or None."""
    weight = TALOS.mass * 9.81
    columns = []
    for c in contacts:
        oMc, cone = _placement(solution, c, k), cone_from_spec(solution.cones[c])
        X, Y, mu = cone.half_length, cone.half_width, cone.friction_slope
        for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
            corner = oMc.act(np.array([sx * X, sy * Y, 0.0]))
            for ex, ey in ((mu, mu), (mu, -mu), (-mu, -mu), (-mu, mu)):
                force = oMc.rotation @ np.array([ex, ey, 1.0])
                columns.append(np.r_[force, np.cross(corner, force)] / weight)
    G = np.array(columns).T  # world wrench at the origin per unit force, over m g
    # sum of contact wrenches = (0, 0, 1, y, -x, 0): the weight at the CoM (x, y), over m g
    if com_xy is not None:
        target = np.array([0.0, 0.0, 1.0, com_xy[1], -com_xy[0], 0.0])
        return linprog(np.zeros(G.shape[1]), A_eq=G, b_eq=target, bounds=(0, None)).status == 0
    A = np.hstack([G, np.array([[0, 0, 0, 0, 1.0, 0]]).T, np.array([[0, 0, 0, -1.0, 0, 0]]).T])
    cost = np.r_[np.zeros(G.shape[1]), -1.0, 0.0]
    bounds = [(0, None)] * G.shape[1] + [(None, None)] * 2
    result = linprog(cost, A_eq=A, b_eq=[0, 0, 1.0, 0, 0, 0], bounds=bounds)
    return float(result.x[-2]) if result.status == 0 else None


def _com(solution, k):
    return pin.centerOfMass(TALOS.model, TALOS.model.createData(), solution.q[k])


def test_hand_support_solves_and_verifies(with_hand):
    assert with_hand.success, with_hand.stats
    report = planner.verify(with_hand)
    assert report.ok, report
    com = _com(with_hand, -1)
    target = problems.build("talos_hand_support").keyframes[-1].com[0]
    assert com[0] == pytest.approx(target, abs=1e-6)
    assert with_hand.wrenches["right_hand"][-1, 2] > 10.0  # the hand pushes on the wall


def test_the_hand_is_what_holds_the_com_beyond_the_toes(with_hand, without_hand):
    """Static equilibrium at the last point (v = a = 0), by an LP over contact forces: the feet
    alone cannot hold the CoM at the target, the feet and the hand can. The feet stand where
    the problem puts them (their placements in ``q0``), so no plan without the hand reaches
    the target in equilibrium, and Ipopt does not report one."""
    feet = ["left_foot", "right_foot"]
    com = _com(with_hand, -1)
    assert _static_lp(with_hand, [*feet, "right_hand"], -1, com[:2])
    assert not _static_lp(with_hand, feet, -1, com[:2])
    front = _static_lp(with_hand, feet, -1)
    assert com[0] - front > 0.05  # 5 cm beyond what the feet hold

    problem = problems.build("talos_hand_support", use_hand=False)
    at_start = types.SimpleNamespace(q=problem.q0[None], cones=with_hand.cones)
    for foot in feet:
        assert _placement(with_hand, foot, -1).isApprox(_placement(at_start, foot, 0), 1e-6)
    # the largest CoM x the feet hold, over every CoM y: the target x lies beyond it
    assert problem.keyframes[-1].com[0] > _static_lp(at_start, feet, 0) + 0.05
    assert not without_hand.success, without_hand.stats


def test_unknown_contact_and_a_hand_that_cannot_fit_are_named():
    p = Problem(
        TALOS, environment=Environment(0.8, [Surface("post", np.eye(3), [0.4, 0, 0.9], 0.01, 0.01, 0.5)])
    )
    with pytest.raises(RobotError) as info:
        p.phase({"left_foot": "ground", "left_knee": "ground"}, 1.0)
    assert info.value.name == "contacts" and "left_knee" in str(info.value)
    with pytest.raises(ContactError) as info:
        p.phase({"left_foot": "ground", "right_foot": "ground", "right_hand": "post"}, 1.0)
    assert info.value.name == "post" and "right_hand" in str(info.value)
    with pytest.raises(ContactError) as info:
        Surface("shelf", np.eye(3), [0.4, 0.0, 0.9], 0.0, 0.2, 0.5)
    assert info.value.name == "shelf.half_length" and "zero area" in str(info.value)


# ------------------------------------------------------------------ friction per surface
def _in_corner_cone(wrench, half_length, half_width, mu):
    """LP: four corner forces in friction pyramids of slope mu that sum to the wrench."""
    columns = []
    for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
        corner = np.array([sx * half_length, sy * half_width, 0.0])
        for ex, ey in ((mu, mu), (mu, -mu), (-mu, -mu), (-mu, mu)):
            force = np.array([ex, ey, 1.0])
            columns.append(np.r_[force, np.cross(corner, force)])
    G = np.array(columns).T
    scale = max(abs(wrench[2]), 1.0)
    result = linprog(np.zeros(16), A_eq=G / scale, b_eq=np.asarray(wrench) / scale, bounds=(0, None))
    return result.status == 0


def _friction_ratio(wrenches):
    loaded = wrenches[wrenches[:, 2] > 1.0]
    return loaded, np.abs(loaded[:, :2]).max(axis=1) / loaded[:, 2]


def test_a_low_friction_surface_sets_its_stance_cone():
    """The wall of mu 0.4 (the hand's material 0.6, the planning mu 0.8), centroidal plans (the
    full-dynamics default pushes nearly along the wall's normal): every loaded hand wrench is in
    the corner-force cone of the wall's mu (LP), and the friction rows saturate at it, where on
    the default wall (mu 0.6) the plan uses more."""
    centroidal = {"dynamics": "centroidal"}
    solution = planner.solve(problems.build("talos_hand_support", wall_mu=0.4, **centroidal), verbose=False)
    assert solution.success, solution.stats
    pad = TALOS.contacts["right_hand"]
    scale = problems.build("talos_hand_support").contact_options("right_hand").cwc_scale
    X, Y = scale * pad.half_length, scale * pad.half_width
    loaded, ratio = _friction_ratio(solution.wrenches["right_hand"])
    assert len(loaded) >= 2
    for w in loaded:  # fz raised by 1e-3 relative: Ipopt's tolerance on the rows
        assert _in_corner_cone(w + np.array([0, 0, 1e-3 * w[2], 0, 0, 0]), X, Y, 0.4)
    assert ratio.max() == pytest.approx(0.4, abs=1e-4)
    assert not _in_corner_cone(loaded[np.argmax(ratio)], X, Y, 0.39)  # the LP tells 0.4 from less
    default_wall = planner.solve(problems.build("talos_hand_support", **centroidal), verbose=False)
    assert _friction_ratio(default_wall.wrenches["right_hand"])[1].max() > 0.5


# ------------------------------------------------------------------ swing clearance
def test_clearance_row_is_the_height_above_a_block_under_the_rectangle():
    """Closed form of the row: over the tread the height above it, well beside it the height
    above the block's bottom, and its smooth block holds the true box (every point of the
    rectangle's column deeper than CLEARANCE_TOLERANCE below the plane breaks the row)."""
    step = Surface("step", np.eye(3), [0.3, 0.0, 0.12], 0.15, 0.4, 0.8)
    point = ca.SX.sym("p", 3)
    row = ca.Function("row", [point], [clearance(step, point)])
    margin = clearance_margin(step)
    assert margin == pytest.approx(
        CLEARANCE_EDGE * np.log(2 * CLEARANCE_DEPTH / CLEARANCE_TOLERANCE) + CLEARANCE_EDGE**2 / 0.3
    )
    rng = np.random.default_rng(3)
    for p in rng.uniform([-0.2, -0.6, -0.2], [0.8, 0.6, 0.4], size=(2000, 3)):
        value = float(row(p))
        u, v, h = p - step.translation
        inside = abs(u) < step.half_length and abs(v) < step.half_width
        outside = abs(u) > step.half_length + margin + 8 * CLEARANCE_EDGE or (
            abs(v) > step.half_width + margin + 8 * CLEARANCE_EDGE
        )
        if inside and h > -CLEARANCE_DEPTH / 2:
            assert value == pytest.approx(h, abs=CLEARANCE_TOLERANCE)  # over the tread: the height above it
        elif outside:
            assert value == pytest.approx(h + CLEARANCE_DEPTH, abs=1e-3)  # beside it: no bound above -D
    # the true box: the rectangle's column from the plane down to the ground (z = 0), edges included
    box = rng.uniform([-1, -1, -0.12], [1, 1, -CLEARANCE_TOLERANCE], size=(2000, 3))
    box[:, 0] *= step.half_length
    box[:, 1] *= step.half_width
    box[::2, 0] = np.sign(box[::2, 0]) * step.half_length  # half of them on an edge
    assert all(float(row(step.translation + b)) < 0 for b in box)


def _penetration(corner: np.ndarray, surface: Surface) -> float:
    """Depth (m) of a world point inside the true box under ``surface`` (its rectangle's
    column from the plane down to z = 0): its distance to the box's nearest face, 0 outside."""
    u, v, h = surface.rotation.T @ (corner - surface.translation)
    depth = surface.translation[2]
    if abs(u) >= surface.half_length or abs(v) >= surface.half_width or not -depth < h < 0:
        return 0.0
    return float(min(-h, surface.half_length - abs(u), surface.half_width - abs(v)))


def test_swinging_soles_stay_out_of_every_step():
    """talos_stairs (3 knots per swing): pinocchio FK of the solved plan puts no corner of a
    swinging sole inside any tread's true box (the left foot goes from the ground to step 2
    past step 1): at the knots to CLEARANCE_TOLERANCE; on the interpolated path (20 samples per
    interval) of the intervals where the sole is off at both ends, where the rows between the
    points hold, to CLEARANCE_TOLERANCE too (0.29 mm measured; 7.2 mm without those rows); in the
    intervals where it lifts off or touches down, where no row holds between the points, to 1 cm."""
    p = problems.build("talos_stairs", knots=3)
    solution = planner.solve(p, verbose=False)
    assert solution.success, solution.stats
    treads = [s for s in p.environment if s.name != "ground"]
    data = TALOS.model.createData()

    def deepest(qs, swinging, contact):
        sole, worst = TALOS.contacts[contact], 0.0
        for q in qs[swinging]:
            pin.framesForwardKinematics(TALOS.model, data, q)
            oMf = data.oMf[TALOS.frame_id(sole.frame)]
            for x, y in sole.corners():
                corner = oMf.act(np.array([x, y, 0.0]))
                worst = max([worst, *(_penetration(corner, tread) for tread in treads)])
        return worst

    dense = np.linspace(solution.t[0], solution.t[-1], 20 * len(solution.t))
    sampled = solution.sample(dense, TALOS.model)
    for contact in TALOS.feet:
        assert (~solution.active[contact]).any()
        at_knots = deepest(solution.q, ~solution.active[contact], contact)
        assert at_knots <= CLEARANCE_TOLERANCE + 1e-6, (contact, at_knots)
        swinging = ~solution.active_at(contact, dense)
        between = deepest(sampled["q"], swinging, contact)
        assert between <= 0.01, (contact, between)
        # intervals off at both ends: the interval of each sample (a knot starts its interval)
        interval = np.clip(np.searchsorted(solution.t, dense, side="right") - 1, 0, len(solution.t) - 2)
        off = ~solution.active[contact][interval] & ~solution.active[contact][interval + 1]
        assert off.any() and (swinging & ~off).any()
        rows_hold = deepest(sampled["q"], swinging & off, contact)
        assert rows_hold <= CLEARANCE_TOLERANCE, (contact, rows_hold)
    # the rows see step 1 for the left foot, which never stands on it
    nlp = NLP(p, build=False)
    assert "step_1" in nlp.swing.surfaces("left_foot")


def test_flat_ground_swing_rows_are_the_ground_alone():
    """No clearance row is added on flat ground: each foot's swing rows are those above the ground."""
    nlp = NLP(problems.build("talos_step", knots=3), build=False)
    assert all(nlp.swing.surfaces(c) == ["ground"] for c in nlp.contacts)


def test_drift_of_a_hand_at_a_time_rounded_onto_its_first_stance_knot(with_hand):
    """The between-knots drift check takes a time one ulp before the hand's first stance knot,
    which the interpolated flags may read active, on that stance: the hand's drift there is its
    distance to its foothold at the knot (pinocchio FK), not an IndexError."""
    footholds = verification._footholds(with_hand)
    first = footholds["right_hand"][0][0]
    assert first > 0  # the hand's only stance starts after t = 0
    frames = {c: TALOS.contacts[c].frame for c in with_hand.contacts}
    time = np.nextafter(with_hand.t[first], 0.0)
    active = {c: np.array([True]) for c in with_hand.contacts}
    position, rotation = verification._drift(
        TALOS.model, frames, footholds, with_hand.q[first : first + 1], active, [0], [time], with_hand.t
    )
    data = TALOS.model.createData()
    pin.framesForwardKinematics(TALOS.model, data, with_hand.q[first])
    hand = footholds["right_hand"][0][1].actInv(data.oMf[TALOS.frame_id(frames["right_hand"])])
    feet = [
        np.linalg.norm(footholds[f][0][1].actInv(data.oMf[TALOS.frame_id(frames[f])]).translation)
        for f in TALOS.feet
    ]
    assert position[0] == pytest.approx(max(np.linalg.norm(hand.translation), *feet), abs=1e-12)
    assert position[0] < 1e-6 and rotation[0] < 1e-6
    assert planner.verify(with_hand, TALOS).ok


def test_a_point_hand_pushes_a_force_in_its_friction_cone():
    """talos_hand_support with the hand a point contact (a friction cone, no torque): solved and
    verified, the hand's torques zero, its force in the pyramid of mu 0.6 (closed form)."""
    point = ContactSurface("right_hand", 0, 0, 0.6, kind="hand")
    problem = problems.build("talos_hand_support")
    problem.robot = dataclasses.replace(TALOS, contacts={**TALOS.contacts, "right_hand": point})
    solution = planner.solve(problem, verbose=False)
    assert solution.success, solution.stats
    assert planner.verify(solution).ok
    w = solution.wrenches["right_hand"]
    assert np.all(w[:, 3:] == 0.0) and w[:, 2].max() > 10.0
    assert np.all(np.abs(w[:, :2]) <= 0.6 * w[:, 2:3] * (1 + 1e-6) + 1e-6)


# ------------------------------------------------------------------ swing clearance between the points
def _swing_interval_blocks(nlp):
    """The NLP's between-point swing clearance blocks, by contact."""
    prefix = "swing_interval_"
    return {
        b.function.name().removeprefix(prefix): b
        for b in nlp.block_nlp.blocks
        if b.function.name().startswith(prefix)
    }


@pytest.mark.parametrize("scheme", ["trapezoidal", "hermite-simpson"])
def test_rows_between_the_points_are_the_clearance_of_the_interpolated_corners(scheme):
    """talos_stairs (3 knots): each swinging contact's rows between the points hold at the
    fractions strictly between the scheme's points (1/3, 2/3; Hermite-Simpson 1/4, 3/4) of exactly the
    intervals where the contact is off at a point, above every surface where it is off at every
    point and above its kept surfaces (SwingClearance.kept_surfaces) where it lifts off or
    touches down, and at random variables they are the
    clearance of the sole's corners placed by pinocchio FK on Scheme.interpolate's configuration
    (q_l = integrate(qref, dq_l), then integrate(q_l, dq(s)))."""
    nlp = NLP(problems.build("talos_stairs", knots=3, scheme=scheme))
    model, data, s = TALOS.model, TALOS.model.createData(), nlp.grid.points_per_interval
    fractions = nlp.swing.fractions()
    assert fractions == pytest.approx([1 / 3, 2 / 3] if s == 1 else [1 / 4, 3 / 4])
    blocks = _swing_interval_blocks(nlp)
    assert sorted(blocks) == sorted(TALOS.feet)
    rng = np.random.default_rng(7)
    for c, block in blocks.items():
        i = nlp.contacts.index(c)
        points = nlp.grid.interval_points()
        swinging = [n for n, pts in enumerate(points) if not nlp.active[i, pts].all()]
        assert block.n_instances == len(swinging) > 0
        np.testing.assert_array_equal(block.index[:, 0] // nlp.n_x, points[swinging, 0])
        sole, surfaces = TALOS.contacts[c], nlp.swing.surfaces(c)
        kept = [nlp.swing.kept_surfaces(c, points[n], nlp.sym, nlp.guess.q) for n in swinging]
        off = [k for n, k in zip(swinging, kept, strict=True) if not nlp.active[i, points[n]].any()]
        assert off and all(k == surfaces for k in off)
        kept_rows = sum(len(k) for k in kept) * len(sole.swing_points())
        assert len(block.rows) == len(fractions) * kept_rows
        assert all(b >= 0 for b in block.lb) and "of interval" in block.names[0][0]
        for instance in rng.choice(block.n_instances, size=2, replace=False):
            X = np.column_stack(
                [
                    rng.normal(0, 0.05, (s + 1, nlp.nv)),
                    rng.normal(0, 0.5, (s + 1, nlp.nv)),
                    rng.normal(0, 2.0, (s + 1, nlp.nv)),
                    rng.normal(0, 1.0, (s + 1, nlp.n_x - 3 * nlp.nv)),
                ]
            )
            duration = rng.uniform(0.5, 1.5)
            z = np.r_[X.ravel(), duration]
            params = block.params[instance]
            qref, h = params[: nlp.nq], duration * params[-1]
            rows = np.array(block.function(z, params)[0]).ravel()
            left = pin.integrate(model, qref, X[0, : nlp.nv])
            V, A = X[:, nlp.nv : 2 * nlp.nv], X[:, 2 * nlp.nv : 3 * nlp.nv]
            oracle = []
            for fraction in fractions:
                q = pin.integrate(model, left, nlp.problem.scheme.interpolate(V, A, 0, h, fraction).dq)
                pin.framesForwardKinematics(model, data, q)
                oMf = data.oMf[TALOS.frame_id(sole.frame)]
                corners = [oMf.act(np.array([x, y, 0.0])) for x, y in sole.swing_points()]
                oracle += [
                    float(clearance(nlp.problem.environment.surface(name), ca.DM(corner)))
                    for name in surfaces
                    for corner in corners
                ]
            np.testing.assert_allclose(rows, oracle, atol=1e-9)


def test_flat_ground_nlp_has_no_rows_between_the_points():
    """On flat ground (talos_step, talos_walk) no between-point clearance block is built; with one
    surface more (a box far to the side, out of reach) each interval a contact is off the ground in
    (lift-off and touch-down ones too) gets the rows of its fractions off the ground and the box,
    and nothing else changes."""
    for name in ("talos_step", "talos_walk"):
        nlp = NLP(problems.build(name, knots=2))
        assert not _swing_interval_blocks(nlp)
        assert not any(row.startswith("swing clearance") and "of interval" in row for row, _ in nlp.row_names)
    flat = NLP(problems.build("talos_step", knots=2))
    p = problems.build("talos_step", knots=2)
    box = Surface("box", np.eye(3), [0.0, 3.0, 0.2], 0.2, 0.2, 0.8)
    p.environment = Environment(0.8, [*(s for s in p.environment if s.name != "ground"), box])
    boxed = NLP(p)
    added = 0
    for i, c in enumerate(boxed.contacts):
        off = sum(not boxed.active[i, pts].all() for pts in boxed.grid.interval_points())
        corners = len(TALOS.contacts[c].swing_points())
        assert boxed.swing.surfaces(c) == ["ground", "box"]
        added += off * len(boxed.swing.fractions()) * 2 * corners  # between the points
        added += int((~boxed.active[i]).sum()) * corners  # the box's rows at the points
    assert added > 0 and boxed.block_nlp.n_g == flat.block_nlp.n_g + added
    assert boxed.n_variables == flat.n_variables


def test_robustness_replays_on_the_solution_s_surfaces(with_hand, monkeypatch):
    """``planner simulate --robustness`` bisects in the same scene as ``planner simulate``: the
    wall the hand leans on is in the MuJoCo model (without it the hand would push on air)."""
    import planner.sim.simulate as simulate

    scenes = []
    monkeypatch.setattr(simulate, "_robustness_of", lambda *args: scenes.append(args[-1]))
    simulate.robustness(with_hand, ["qp"], robot=TALOS)
    (sim,) = scenes
    names = [sim.model.geom(g).name for g in range(sim.model.ngeom)]
    assert "surface_wall" in names
    assert names.count("surface_wall") == 1
