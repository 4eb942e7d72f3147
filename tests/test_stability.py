"""Tests of :mod:`planner.giwc` (and point contacts of :mod:`planner.cwc`) against oracles.

The oracles never use the cones' face or span matrices: a linear program (scipy's HiGHS)
over the corner forces of every contact, each in its friction pyramid, built from the
contacts' sizes and placements only; the convex hull of the sole corners
(``scipy.spatial.ConvexHull``) for coplanar feet; Newton-Euler sums over point masses.
Many independent LPs are solved as the blocks of one block-diagonal LP. The faces and the
regions are also computed by double description (pycddlib, a test-only dependency: it
compiles) from the same generators, independently of the runtime's Qhull path.
"""

import math
import os
from dataclasses import dataclass

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from planner.constants import GRAVITY_VECTOR
from planner.cwc import ContactWrenchCone
from planner.environment import Environment
from planner.errors import ContactError
from planner.giwc import giwc, gravito_inertial_wrench, static_com_region
from planner.scenes import rotation_rpy
from planner.wrench_cone import WrenchCone

try:
    import cdd
except ImportError as exc:  # pragma: no cover - depends on the installed extras
    if os.environ.get("CI") == "true":
        raise
    cdd, CDD_MISSING = None, f"pycddlib is not installed: {exc}"
else:
    CDD_MISSING = ""

LP_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
LP_BATCH = 50  # independent LPs per block-diagonal LP (fastest size here)
N_STANCES = 2000
N_WRENCHES = 2  # random wrenches per stance
N_COMS = 2  # random CoM positions per stance
PUSH = 1e-6  # relative push across the boundary
RAY_MAX = 1e3
PYRAMID = np.array([[1.0, 0.0, -1.0], [-1.0, 0.0, -1.0], [0.0, 1.0, -1.0], [0.0, -1.0, -1.0]])
KINDS = ("flat", "ramp", "wall", "stones", "points")


# ----------------------------------------------------------------------------
# Corner-force oracle
# ----------------------------------------------------------------------------


def _cross_matrix(v: np.ndarray) -> np.ndarray:
    return np.array([np.cross(v, e) for e in np.eye(3)]).T


@dataclass
class ForceModel:
    """Corner forces of all contacts: ``G @ f`` is their wrench at ``origin`` (world), ``A @ f <= 0``.

    ``f`` stacks each corner's force in its contact frame (3 per corner); a point
    contact has one corner.
    """

    G: np.ndarray
    A: np.ndarray

    @classmethod
    def of(cls, contacts, origin=(0.0, 0.0, 0.0)) -> "ForceModel":
        G_blocks, A_blocks = [], []
        for cone, R, p in contacts:
            X, Y, (cx, cy) = cone.half_length, cone.half_width, cone.center
            signs = [(0.0, 0.0)] if X == Y == 0.0 else [(1, 1), (1, -1), (-1, -1), (-1, 1)]
            for sx, sy in signs:
                corner = np.asarray(p) + R @ np.array([cx + sx * X, cy + sy * Y, 0.0]) - origin
                G_blocks.append(np.vstack([R, _cross_matrix(corner) @ R]))
                A_blocks.append(PYRAMID * [1.0, 1.0, cone.friction_slope])
        return cls(np.hstack(G_blocks), sp.block_diag(A_blocks).toarray())

    def interior_wrench(self) -> np.ndarray:
        """Wrench of unit normal forces at every corner (in the cone's interior)."""
        return self.G @ np.tile([0.0, 0.0, 1.0], self.G.shape[1] // 3)

    def random_wrenches(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Wrenches (n, 6) of corner forces spread around their pyramids, some generic."""
        corners = self.G.shape[1] // 3
        fz = rng.uniform(-0.05, 1.0, (n, corners))
        ft = rng.uniform(-2.5, 2.5, (n, corners, 2)) * fz[..., None]
        slopes = -self.A[::4, 2::3].sum(axis=1)  # friction slope per corner
        f = np.concatenate([ft * slopes[:, None], fz[..., None]], axis=-1).reshape(n, -1)
        W = f @ self.G.T
        generic = rng.random(n) < 0.15
        W[generic] = rng.normal(size=(generic.sum(), 6)) * [1, 1, 2, 0.5, 0.5, 0.3]
        return W


def _solve(models, rhs, extra, objective_sign, bounds_extra):
    """One LP per (model, rhs, extra column): variables (f, s), A f + a s <= 0, G f + g s = rhs."""
    out = []
    for start in range(0, len(models), LP_BATCH):
        ms = models[start : start + LP_BATCH]
        K = len(ms)
        a_cols = [e[0] for e in extra[start : start + K]]
        g_cols = [e[1] for e in extra[start : start + K]]
        A_ub = sp.hstack([sp.block_diag([m.A for m in ms]), sp.block_diag([c[:, None] for c in a_cols])])
        A_eq = sp.hstack([sp.block_diag([m.G for m in ms]), sp.block_diag([c[:, None] for c in g_cols])])
        n_f = A_ub.shape[1] - K
        c = np.r_[np.zeros(n_f), objective_sign * np.ones(K)]
        bounds = [(None, None)] * n_f + [bounds_extra] * K
        res = linprog(
            c,
            A_ub.tocsr(),
            np.zeros(A_ub.shape[0]),
            A_eq.tocsr(),
            np.concatenate(rhs[start : start + K]),
            bounds=bounds,
            method="highs-ds",
            options=LP_OPTIONS,
        )
        assert res.status == 0, res.message
        out.append(res.x[n_f:])
    return np.concatenate(out)


def lp_margin(models, W):
    """Largest delta <= 1 with corner forces ``A f + delta <= 0`` making each wrench: >= 0 iff feasible."""
    extra = [(np.ones(m.A.shape[0]), np.zeros(6)) for m in models]
    return _solve(models, list(W), extra, -1.0, (None, 1.0))


def lp_ray(models, W0, D):
    """Largest t <= RAY_MAX with ``w0 + t d`` made by corner forces in their pyramids."""
    extra = [(np.zeros(m.A.shape[0]), -d) for m, d in zip(models, D, strict=True)]
    return _solve(models, list(W0), extra, -1.0, (0.0, RAY_MAX))


def static_wrench(xy) -> np.ndarray:
    """Contact wrench at the world origin holding a static robot of weight 1 N with its CoM at ``xy``."""
    x, y = xy
    return np.array([0.0, 0.0, 1.0, y, -x, 0.0])


def in_polygon(vertices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Point in a convex counter-clockwise polygon (False for fewer than 3 vertices)."""
    points = np.atleast_2d(points)
    if len(vertices) < 3:
        return np.zeros(len(points), dtype=bool)
    a, b = vertices, np.roll(vertices, -1, axis=0)
    edge, rel = b - a, points[:, None, :] - a[None]
    cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
    return np.all(cross >= 0.0, axis=1)


def polygon_area(vertices: np.ndarray) -> float:
    x, y = vertices.T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


# ----------------------------------------------------------------------------
# Random stances
# ----------------------------------------------------------------------------


def _sole(rng, mu: float | None = None) -> ContactWrenchCone:
    friction = "inscribed" if rng.random() < 0.2 else "pyramid"
    mu = rng.uniform(0.4, 1.0) if mu is None else mu
    return ContactWrenchCone(rng.uniform(0.05, 0.12), rng.uniform(0.03, 0.07), mu, friction)


def _on(surface, cone, x, y, yaw):
    R, p = surface.placement(x, y, yaw)
    return cone, R, p


def random_stance(kind: str, rng: np.random.Generator) -> list:
    """Contacts ``(cone, R, p)`` of one random stance of the given kind (always full-dimensional)."""
    mu = rng.uniform(0.5, 1.0)
    if kind == "flat":  # coplanar feet (and sometimes a point contact) on the ground or a table top
        env = Environment.table(rng.uniform(0.5, 1.0), mu) if rng.random() < 0.3 else Environment.flat(mu)
        top = env.surface("table" if "table" in env.names else "ground")
        centre = top.translation[:2] if top.name == "table" else np.zeros(2)
        contacts = []
        for _ in range(rng.integers(2, 4)):
            x, y = centre + rng.uniform(-0.3, 0.3, 2)
            contacts.append(_on(top, _sole(rng), x - centre[0], y - centre[1], rng.uniform(-np.pi, np.pi)))
        if rng.random() < 0.3:
            x, y = rng.uniform(-0.3, 0.3, 2)
            contacts.append(_on(top, ContactWrenchCone.point(mu), x, y, 0.0))
        return contacts
    if kind == "ramp":  # a foot on a 15 deg ramp, a foot on the ground
        env = Environment.ramp(15.0, mu, start_x=0.0)
        ramp, ground = env.surface("ramp"), env.surface("ground")
        return [
            _on(ramp, _sole(rng), rng.uniform(-0.8, -0.3), rng.uniform(-0.2, 0.3), rng.uniform(-0.5, 0.5)),
            _on(ground, _sole(rng), rng.uniform(-0.4, -0.1), rng.uniform(-0.3, 0.0), rng.uniform(-0.5, 0.5)),
        ]
    if kind == "wall":  # two feet on the ground, a hand (palm or fingertip) on a wall ahead
        # friction low enough that hand and feet cannot squeeze the wall and the ground
        # (atan(mu_hand sqrt 2) + atan(mu_feet sqrt 2) < 90 deg): the static region is bounded
        mu, mu_hand = rng.uniform(0.4, 0.7), rng.uniform(0.3, 0.5)
        env = Environment.wall(rng.uniform(0.4, 0.8), mu_hand, yaw_deg=rng.uniform(-40, 40))
        wall, ground = env.surface("wall"), env.surface("ground")
        hand = (
            ContactWrenchCone(0.04, 0.04, mu_hand) if rng.random() < 0.5 else ContactWrenchCone.point(mu_hand)
        )
        y = rng.uniform(-0.15, 0.15, 2)
        return [
            _on(ground, _sole(rng, mu), rng.uniform(-0.2, 0.2), 0.1 + y[0], rng.uniform(-0.4, 0.4)),
            _on(ground, _sole(rng, mu), rng.uniform(-0.2, 0.2), -0.1 + y[1], rng.uniform(-0.4, 0.4)),
            _on(wall, hand, rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.5), rng.uniform(-np.pi, np.pi)),
        ]
    if kind == "stones":  # feet on stones tilted by up to 20 deg, at different heights
        n = rng.integers(2, 4)
        stones = [
            (
                *rng.uniform(-0.4, 0.4, 2),
                rng.uniform(0.0, 0.3),
                *rng.uniform(-20.0 / math.sqrt(2), 20 / math.sqrt(2), 2),
            )
            for _ in range(n)
        ]
        env = Environment.stepping_stones(stones, mu)
        return [_on(s, _sole(rng), *rng.uniform(-0.03, 0.03, 2), rng.uniform(-np.pi, np.pi)) for s in env]
    # points: 3 or 4 point contacts on planes tilted by up to 30 deg, sometimes with a sole
    contacts = []
    for _ in range(rng.integers(3, 5)):
        R = rotation_rpy(*np.radians(rng.uniform(-21.0, 21.0, 2)), rng.uniform(-np.pi, np.pi))
        p = np.r_[rng.uniform(-0.4, 0.4, 2), rng.uniform(0.0, 0.4)]
        contacts.append((ContactWrenchCone.point(rng.uniform(0.4, 1.0)), R, p))
    if rng.random() < 0.3:
        contacts.append((_sole(rng), rotation_rpy(0.0, 0.0, rng.uniform(-np.pi, np.pi)), np.zeros(3)))
    return contacts


@dataclass
class Sample:
    kinds: list
    stances: list
    cones: list  # GIWC of each stance at its origin
    regions: list  # static CoM region of each stance
    wrench_agree: np.ndarray  # per stance: all random wrenches agree
    n_wrench_inside: int
    boundary_agree: np.ndarray  # per stance: the pushed wrenches agree
    com_agree: np.ndarray  # per stance: all random CoMs agree
    com_boundary_agree: np.ndarray  # per stance with a region: the pushed CoMs agree
    n_com_inside: int


@pytest.fixture(scope="module")
def sample() -> Sample:
    rng = np.random.default_rng(15)
    kinds = [KINDS[i % len(KINDS)] for i in range(N_STANCES)]
    stances = [random_stance(kind, rng) for kind in kinds]
    origins = [np.r_[rng.uniform(-0.3, 0.3, 2), rng.uniform(0.0, 1.0)] for _ in stances]
    cones = [giwc(s, o) for s, o in zip(stances, origins, strict=True)]
    models = [ForceModel.of(s, o) for s, o in zip(stances, origins, strict=True)]

    # random wrenches at O: LP margin vs GIWC
    W = [m.random_wrenches(rng, N_WRENCHES) for m in models]
    delta = lp_margin([m for m in models for _ in range(N_WRENCHES)], np.concatenate(W)).reshape(
        -1, N_WRENCHES
    )
    inside = np.array([c.contains(w) for c, w in zip(cones, W, strict=True)])
    wrench_agree = np.all(inside == (delta >= 0.0), axis=1)

    # boundary along a random ray from an interior wrench, pushed +-PUSH across
    W0 = [m.interior_wrench() for m in models]
    D = [rng.normal(size=6) * [1, 1, 1, 0.4, 0.4, 0.4] * np.linalg.norm(w0) for w0 in W0]
    t = lp_ray(models, W0, D)
    boundary_agree = np.array(
        [
            t_i >= 0.5 * RAY_MAX  # the ray never leaves the cone: nothing to push across
            or (c.contains(w0 + (1 - PUSH) * t_i * d) and not c.contains(w0 + (1 + PUSH) * t_i * d))
            for c, w0, d, t_i in zip(cones, W0, D, t, strict=True)
        ]
    )

    # static CoM region: LP at random CoMs, and across the boundary along a ray
    regions = [static_com_region(c) for c in cones]
    static_models = [ForceModel.of(s) for s in stances]
    coms = []
    for s in stances:
        xy = np.array([p[:2] for _, _, p in s])
        lo, hi = xy.min(axis=0) - 0.3, xy.max(axis=0) + 0.3
        coms.append(rng.uniform(lo, hi, (N_COMS, 2)))
    static_delta = lp_margin(
        [m for m in static_models for _ in range(N_COMS)], [static_wrench(c) for cs in coms for c in cs]
    ).reshape(-1, N_COMS)
    com_inside = np.array([in_polygon(r, cs) for r, cs in zip(regions, coms, strict=True)])
    com_agree = np.all(com_inside == (static_delta >= 0.0), axis=1)

    with_region = [i for i, r in enumerate(regions) if len(r) >= 3]
    starts = [regions[i].mean(axis=0) for i in with_region]
    angles = rng.uniform(-np.pi, np.pi, len(with_region))
    U = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    T = lp_ray(
        [static_models[i] for i in with_region],
        [static_wrench(c) for c in starts],
        [np.array([0.0, 0.0, 0.0, u[1], -u[0], 0.0]) for u in U],
    )
    com_boundary_agree = np.array(
        [
            in_polygon(regions[i], c + (1 - PUSH) * t_i * u)[0]
            and not in_polygon(regions[i], c + (1 + PUSH) * t_i * u)[0]
            for i, c, u, t_i in zip(with_region, starts, U, T, strict=True)
        ]
    )
    return Sample(
        kinds,
        stances,
        cones,
        regions,
        wrench_agree,
        int((delta >= 0).sum()),
        boundary_agree,
        com_agree,
        com_boundary_agree,
        int(com_inside.sum()),
    )


# ----------------------------------------------------------------------------
# GIWC and static region vs the LP
# ----------------------------------------------------------------------------


def _report(name: str, agree: np.ndarray, kinds: list) -> str:
    per_kind = ", ".join(
        f"{k} {np.mean([a for a, kk in zip(agree, kinds, strict=True) if kk == k]):.1%}" for k in KINDS
    )
    return f"{name}: {len(agree)} stances, {agree.mean():.2%} agreement ({per_kind})"


def test_random_wrenches_agree_with_lp(sample):
    n = N_STANCES * N_WRENCHES
    print(
        _report("random wrenches", sample.wrench_agree, sample.kinds), f"{sample.n_wrench_inside}/{n} inside"
    )
    assert len(sample.stances) >= 2000
    assert sample.wrench_agree.all(), np.flatnonzero(~sample.wrench_agree)[:10]
    assert 0.2 < sample.n_wrench_inside / n < 0.8  # both sides exercised


def test_near_boundary_wrenches_agree_with_lp(sample):
    print(_report("wrenches pushed 1e-6 across the boundary", sample.boundary_agree, sample.kinds))
    assert sample.boundary_agree.all(), np.flatnonzero(~sample.boundary_agree)[:10]


def test_static_region_agrees_with_lp(sample):
    n = N_STANCES * N_COMS
    print(_report("random CoMs", sample.com_agree, sample.kinds), f"{sample.n_com_inside}/{n} inside")
    assert sample.com_agree.all(), np.flatnonzero(~sample.com_agree)[:10]
    assert 0.1 < sample.n_com_inside / n < 0.9


def test_static_region_boundary_agrees_with_lp(sample):
    agree = sample.com_boundary_agree
    print(f"CoMs pushed 1e-6 across the region boundary: {len(agree)} stances, {agree.mean():.2%} agreement")
    assert len(agree) > 0.8 * N_STANCES
    assert agree.all(), np.flatnonzero(~agree)[:10]


def test_coplanar_static_region_is_the_support_polygon(sample):
    flat = [i for i, k in enumerate(sample.kinds) if k == "flat"]
    for i in flat:
        corners = []
        for cone, R, p in sample.stances[i]:
            X, Y = cone.half_length, cone.half_width
            signs = [(0, 0)] if cone.is_point else [(1, 1), (1, -1), (-1, -1), (-1, 1)]
            corners += [(p + R @ [sx * X, sy * Y, 0.0])[:2] for sx, sy in signs]
        hull = ConvexHull(np.array(corners))
        expected = hull.points[hull.vertices]
        region = sample.regions[i]
        assert len(region) == len(expected), (i, region, expected)
        assert np.abs(region[:, None] - expected[None]).max(axis=-1).min(axis=1).max() < 1e-9
        assert math.isclose(polygon_area(region), hull.volume, rel_tol=1e-9)
    print(f"{len(flat)} coplanar stances: static region = support polygon")


def test_giwc_faces_are_facets(sample):
    """Every generator satisfies every row; each row is tight on 5 independent generators; no duplicates."""
    for cone in sample.cones[:40]:
        V = cone.span / np.linalg.norm(cone.span, axis=0)
        F = cone.faces
        assert np.allclose(np.linalg.norm(F, axis=1), 1.0)
        assert (F @ V).max() < 1e-9
        for row in F:
            tight = V[:, np.abs(row @ V) < 1e-9]
            assert np.linalg.matrix_rank(tight, tol=1e-7) == 5
        gaps = np.linalg.norm(F[:, None] - F[None], axis=-1) + 10 * np.eye(len(F))
        assert gaps.min() > 1e-6


# ----------------------------------------------------------------------------
# Double description (pycddlib) oracle
# ----------------------------------------------------------------------------

CDD_ORDERS = ("MAX_INDEX", "MIN_INDEX", "LEX_MIN", "LEX_MAX")
"""Orders in which cdd adds the generators; floating-point double description sometimes
drops a face, differently in different orders."""


def _unique_rows(rows: np.ndarray) -> np.ndarray:
    """The rows farther than 1e-9 from every earlier row."""
    distances = np.linalg.norm(rows[:, None] - rows[None], axis=-1)
    return rows[~np.any(np.tril(distances <= 1e-9, -1), axis=1)]


def _same_rows(a: np.ndarray, b: np.ndarray, tolerance: float = 1e-7) -> bool:
    if a.shape != b.shape:
        return False
    return len(a) == 0 or np.abs(a[:, None] - b[None]).max(axis=-1).min(axis=1).max() < tolerance


def cdd_faces(span: np.ndarray) -> np.ndarray | None:
    """Unit face rows of the cone of ``span`` (6, N) by double description, or None.

    A face form is accepted once two row orders of :data:`CDD_ORDERS` give the same rows;
    None when no two agree (cdd's floating point failed on the stance).
    """
    unit = span / np.linalg.norm(span, axis=0)
    rays = np.hstack([np.zeros((unit.shape[1], 1)), unit.T])  # cdd's generator rows (t, x), t = 0
    mat = cdd.matrix_from_array(rays, rep_type=cdd.RepType.GENERATOR)
    results = []
    for order in CDD_ORDERS:
        try:
            H = cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat, getattr(cdd.RowOrderType, order)))
        except RuntimeError:  # cdd: "numerical inconsistency"
            continue
        array = np.array(H.array, dtype=float).reshape(-1, 7)
        rows = -array[:, 1:]  # (0, a): a.x >= 0
        rows = np.vstack([rows, -rows[sorted(H.lin_set)]])
        rows = _unique_rows(rows / np.linalg.norm(rows, axis=1, keepdims=True))
        if any(_same_rows(rows, other) for other in results):
            return rows
        results.append(rows)
    return None


def cdd_region(faces: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Static CoM region (vertices, any order) of a GIWC's faces at ``origin``, by cdd."""
    A = np.stack([-faces[:, 4], faces[:, 3]], axis=1)
    b = -faces[:, 2] + faces[:, 3] * origin[1] - faces[:, 4] * origin[0]
    mat = cdd.matrix_from_array(np.hstack([b[:, None], -A]), rep_type=cdd.RepType.INEQUALITY)
    V = cdd.copy_generators(cdd.polyhedron_from_matrix(mat))
    array = np.array(V.array, dtype=float).reshape(-1, 3)
    assert not V.lin_set and np.all(array[:, 0] == 1.0), "bounded regions only"
    return array[:, 1:]


def distance_to_polygon(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Euclidean distance (m) of points (n, 2) to a convex counter-clockwise polygon (0 inside)."""
    if len(vertices) == 1:
        return np.linalg.norm(points - vertices[0], axis=1)
    a, b = vertices, np.roll(vertices, -1, axis=0)
    edge = b - a
    along = np.einsum("pkj,kj->pk", points[:, None] - a[None], edge) / np.einsum("kj,kj->k", edge, edge)
    s = np.clip(along, 0.0, 1.0)
    nearest = np.linalg.norm(points[:, None] - (a[None] + s[..., None] * edge[None]), axis=-1).min(axis=1)
    inside = in_polygon(vertices, points) if len(vertices) >= 3 else np.zeros(len(points), dtype=bool)
    return np.where(inside, 0.0, nearest)


@pytest.mark.skipif(cdd is None, reason=CDD_MISSING)
def test_giwc_and_static_region_agree_with_double_description(sample):
    """Qhull's faces (the runtime) equal cdd's up to order, face for face; the regions coincide."""
    faces_agree, region_gap, failed, counts = [], [], [], {kind: [] for kind in KINDS}
    for index, (kind, cone, region) in enumerate(
        zip(sample.kinds, sample.cones, sample.regions, strict=True)
    ):
        faces = cdd_faces(cone.span)
        if faces is None:
            failed.append(index)
            continue
        faces_agree.append(_same_rows(cone.faces, faces))
        counts[kind].append(cone.face_count)
        expected = cdd_region(faces, cone.origin)
        gap = max(
            distance_to_polygon(region, expected).max(initial=0.0),
            distance_to_polygon(expected, region).max(initial=0.0),
        )
        region_gap.append(gap if len(expected) and len(region) else float(len(expected) != len(region)))
    faces_agree, region_gap = np.array(faces_agree), np.array(region_gap)
    summary = ", ".join(f"{k} {min(c)}-{max(c)} (median {int(np.median(c))})" for k, c in counts.items())
    print(
        f"cdd: {len(faces_agree)} stances, faces agree {faces_agree.mean():.2%}, region gap max "
        f"{region_gap.max():.1e} m; cdd failed on {len(failed)}; face counts {summary}"
    )
    assert len(faces_agree) >= 0.98 * N_STANCES  # cdd itself fails now and then (checked by the LP)
    assert faces_agree.all(), np.flatnonzero(~faces_agree)[:10]
    assert region_gap.max() < 1e-7, np.argsort(region_gap)[-10:]


@pytest.mark.skipif(cdd is None, reason=CDD_MISSING)
def test_degenerate_cones_agree_with_double_description():
    """Cones that are not full-dimensional (point contacts): the same cone in both face forms."""
    rng = np.random.default_rng(8)
    for count in (1, 2, 3):
        for _ in range(20):
            contacts = [
                (
                    ContactWrenchCone.point(rng.uniform(0.3, 1.0)),
                    rotation_rpy(*rng.uniform(-0.4, 0.4, 3)),
                    rng.uniform(-0.3, 0.3, 3),
                )
                for _ in range(count)
            ]
            cone = giwc(contacts)
            faces = cdd_faces(cone.span)
            assert faces is not None
            assert cone.face_count == len(faces), count
            W = ForceModel.of(contacts).random_wrenches(rng, 200)
            tolerance = -1e-9 * np.linalg.norm(W, axis=1)
            expected = -(W @ faces.T).max(axis=1) >= tolerance
            assert ((cone.margin(W) >= tolerance) == expected).all()
            assert expected.any() and not expected.all()  # both sides exercised


def test_margin_is_the_distance_to_the_boundary():
    rng = np.random.default_rng(3)
    env = Environment.wall(0.6, 0.7)
    contacts = [
        _on(env.surface("ground"), ContactWrenchCone(0.1, 0.06, 0.7), 0.0, 0.1, 0.1),
        _on(env.surface("ground"), ContactWrenchCone(0.1, 0.06, 0.7), 0.05, -0.1, -0.1),
        _on(env.surface("wall"), ContactWrenchCone(0.04, 0.04, 0.7), 0.0, 0.2, 0.0),
    ]
    cone, model = giwc(contacts), ForceModel.of(contacts)
    W = model.random_wrenches(rng, 400)
    W = W[cone.margin(W) > 1e-3][:100]
    m = cone.margin(W)
    nearest = cone.faces[np.argmax(W @ cone.faces.T, axis=1)]
    r = rng.normal(size=W.shape)
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    models = [model] * (2 * len(W))
    delta = lp_margin(models, np.concatenate([W + 0.999 * m[:, None] * r, W + 1.001 * m[:, None] * nearest]))
    assert (delta[: len(W)] >= 0).all()  # a ball of radius margin is inside
    assert (delta[len(W) :] < 0).all()  # and the nearest face is that far


def test_giwc_of_one_sole_is_its_cwc():
    cone = ContactWrenchCone(0.1, 0.06, 0.8, center=(0.02, -0.01))
    R, p, origin = rotation_rpy(0.2, -0.3, 1.0), np.array([0.3, -0.2, 0.4]), np.array([0.1, 0.0, 0.9])
    faces = giwc([(cone, R, p)], origin).faces
    U = cone.face_matrix_in(R, p - origin)
    U = U / np.linalg.norm(U, axis=1, keepdims=True)
    assert faces.shape == (16, 6)
    assert np.abs(faces[:, None] - U[None]).max(axis=-1).min(axis=1).max() < 1e-9


def test_giwc_does_not_depend_on_the_origin(sample):
    """The same motion is feasible or not whatever O the GIWC and w_gi are taken at."""
    rng = np.random.default_rng(5)
    agree = 0
    for contacts in sample.stances[:100]:
        o1, o2 = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        c1, c2 = giwc(contacts, o1), giwc(contacts, o2)
        for _ in range(5):
            args = (60.0, rng.uniform(-0.3, 0.3, 3) + [0, 0, 0.9], rng.normal(size=3), rng.normal(size=3) * 5)
            w1 = gravito_inertial_wrench(*args, origin=o1)
            w2 = gravito_inertial_wrench(*args, origin=o2)
            assert bool(c1.contains(w1)) == bool(c2.contains(w2))
            agree += 1
    print(f"{agree} motions: GIWC at two origins agree")


# ----------------------------------------------------------------------------
# Gravito-inertial wrench
# ----------------------------------------------------------------------------


def test_gravito_inertial_wrench_is_newton_euler_of_point_masses():
    rng = np.random.default_rng(1)
    masses = rng.uniform(1.0, 10.0, 7)
    r, a = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))  # positions (m), accelerations (m/s²)
    origin = rng.normal(size=3)
    m = masses.sum()
    com = masses @ r / m
    com_acc = masses @ a / m
    L_dot_G = sum(mi * np.cross(ri - com, ai) for mi, ri, ai in zip(masses, r, a, strict=True))
    # contact wrench = total (mass * acceleration) minus gravity, torques about O
    gravity = np.array(GRAVITY_VECTOR)
    force = sum(mi * (ai - gravity) for mi, ai in zip(masses, a, strict=True))
    torque = sum(np.cross(ri - origin, mi * (ai - gravity)) for mi, ri, ai in zip(masses, r, a, strict=True))
    w = gravito_inertial_wrench(m, com, com_acc, L_dot_G, origin)
    assert np.allclose(w, np.r_[force, torque], atol=1e-10)
    static = gravito_inertial_wrench(m, [0.2, -0.1, 0.9])
    assert np.allclose(static, m * 9.81 * static_wrench([0.2, -0.1]))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mass": 0.0}, "mass"),
        ({"mass": True}, "mass"),
        ({"com": [0, 0]}, "com"),
        ({"origin": [0, np.nan, 0]}, "origin"),
    ],
)
def test_gravito_inertial_wrench_bad_input_is_named(kwargs, name):
    args = {"mass": 50.0, "com": [0.0, 0.0, 1.0], **kwargs}
    with pytest.raises(ContactError, match=name) as info:
        gravito_inertial_wrench(**args)
    assert info.value.name == name


# ----------------------------------------------------------------------------
# Point contacts and degenerate cones
# ----------------------------------------------------------------------------


def test_point_contact_cone_is_one_force_in_its_pyramid():
    rng = np.random.default_rng(2)
    for friction in ("pyramid", "inscribed"):
        cone = ContactWrenchCone(0, 0, 0.6, friction=friction, center=(0.03, -0.02))
        s, c = cone.friction_slope, np.array([0.03, -0.02, 0.0])
        assert cone.is_point and cone.span_matrix().shape == (6, 4)
        f = np.c_[rng.uniform(-1.2, 1.2, (500, 2)) * s, np.ones(500)] * rng.uniform(0.1, 2.0, (500, 1))
        W = np.c_[f, np.cross(c, f)]  # the force at the point, moment at the frame origin
        expected = np.all(np.abs(f[:, :2]) <= s * f[:, 2:], axis=1)
        assert (cone.contains(W, tol=1e-12) == expected).all()
        assert 0.3 < expected.mean() < 0.9
        W_torque = W[expected] + np.r_[0, 0, 0, 0, 0, 1e-6]  # any torque about the point is refused
        assert not cone.contains(W_torque).any()
        assert np.all(np.isfinite(cone.margins(W))) and np.all(np.isfinite(cone.yaw_bounds(W)))
        assert np.allclose(cone.cop(W[expected]), c[:2])
        tz_min, tz_max = cone.yaw_bounds(W[expected])
        assert np.allclose(tz_min, W[expected, 5]) and np.allclose(tz_max, W[expected, 5])
        assert np.allclose(cone.rows(W), W @ cone.face_matrix().T)
        assert cone.scaled(0.7).is_point


def test_point_contact_giwc_has_equalities():
    """One point contact: a 3-dimensional cone, 4 friction facets and 3 equalities as row pairs."""
    cone = giwc([(ContactWrenchCone.point(0.5), np.eye(3), np.zeros(3))])
    assert cone.face_count == 10
    f = np.array([0.2, -0.3, 1.0])
    assert cone.contains(np.r_[f, 0, 0, 0], tol=1e-12)
    assert not cone.contains(np.r_[f, 1e-6, 0, 0], tol=1e-12)


def test_two_point_contacts_region_is_the_segment():
    contacts = [
        (ContactWrenchCone.point(0.5), np.eye(3), np.array(p)) for p in ([0.2, 0.1, 0], [-0.1, -0.3, 0])
    ]
    region = static_com_region(contacts)
    assert len(region) == 2
    assert np.allclose(sorted(region.tolist()), [[-0.1, -0.3], [0.2, 0.1]], atol=1e-9)


def test_one_zero_size_is_still_refused():
    for sizes, name in (
        ((0.0, 0.05), "half_length"),
        ((0.1, 0.0), "half_width"),
        ((False, False), "half_length"),
    ):
        with pytest.raises(ContactError, match=name):
            ContactWrenchCone(*sizes, 0.5)


# ----------------------------------------------------------------------------
# Errors and degenerate regions
# ----------------------------------------------------------------------------


def test_squeezing_hands_give_an_unbounded_region():
    hand = ContactWrenchCone(0.04, 0.04, 0.8)
    front = Environment.wall(0.5, 0.8).surface("wall")
    back = Environment.wall(0.5, 0.8, yaw_deg=180.0).surface("wall")
    contacts = [_on(front, hand, 0.0, 0.0, 0.0), _on(back, hand, 0.0, 0.0, 0.0)]
    with pytest.raises(ContactError, match="unbounded") as info:
        static_com_region(contacts)
    assert info.value.name == "contacts"


def test_unstable_stance_has_an_empty_region():
    """A single foot on a 60 deg slope with mu 0.5 cannot hold a static robot anywhere."""
    slope = Environment.ramp(60.0, 0.5).surface("ramp")
    assert static_com_region([_on(slope, ContactWrenchCone(0.1, 0.06, 0.5), 0.0, 0.0, 0.0)]).shape == (0, 2)


@pytest.mark.parametrize(
    ("contacts", "name"),
    [
        ([], "contacts"),
        ([(ContactWrenchCone.point(0.5), np.eye(3))], "contacts[0]"),
        ([("cone", np.eye(3), np.zeros(3))], "contacts[0]"),
        ([(ContactWrenchCone.point(0.5), 2 * np.eye(3), np.zeros(3))], "contacts[0]"),
        ([(ContactWrenchCone.point(0.5), np.eye(3), [0, np.inf, 0])], "contacts[0]"),
    ],
)
def test_bad_contacts_are_named(contacts, name):
    with pytest.raises(ContactError) as info:
        giwc(contacts)
    assert info.value.name == name
    assert name in str(info.value)


def test_wrench_cone_bad_input_is_named():
    with pytest.raises(ContactError, match="span"):
        WrenchCone.spanned_by(np.ones((5, 3)))
    cone = giwc([(ContactWrenchCone(0.1, 0.05, 0.5), np.eye(3), np.zeros(3))])
    with pytest.raises(ContactError, match="w must"):
        cone.margin(np.zeros(5))
    with pytest.raises(ContactError, match="tol"):
        cone.contains(np.zeros(6), tol=-1.0)


# ----------------------------------------------------------------------------
# Per-stance stability of a solution
# ----------------------------------------------------------------------------


def test_stance_margins_are_those_of_the_rnea_base_wrench_and_agree_with_lp():
    """The margin of each stance is that of the total contact wrench pinocchio's RNEA asks the
    floating base for (moved to the stance's origin), and its sign is the LP's feasibility."""
    import pinocchio as pin
    from conftest import synthetic_solution

    import robots
    from planner.stance_report import stance_stability

    robot = robots.load("talos")
    solution = synthetic_solution(robot, 21, 2.0, [0, 6, 14])
    report = stance_stability(solution, robot)
    data = robot.model.createData()
    models, wrenches, margins = [], [], []
    for stance in report.stances:
        pin.framesForwardKinematics(robot.model, data, solution.q[stance.points[0]])
        contacts = []
        for contact, key in zip(stance.contacts, stance.keys, strict=True):
            placement = (
                solution.foothold_placement(key)
                if key in solution.footholds
                else data.oMf[robot.model.getFrameId(robot.contacts[contact].frame)]
            )
            spec = solution.true_cones[contact]  # the true sole, with the least friction (no surface)
            mu = min(spec["mu"], solution.cones[contact]["mu"])
            cone = ContactWrenchCone(spec["half_length"], spec["half_width"], mu)
            contacts.append((cone, placement.rotation, placement.translation))
        for k, margin in zip(stance.points, stance.margin, strict=True):
            base = pin.rnea(robot.model, data, solution.q[k], solution.v[k], solution.a[k])[:6]
            oMb = data.oMi[1]  # the free flyer, placed by the RNEA's forward pass
            force = oMb.rotation @ base[:3]
            torque = oMb.rotation @ base[3:] + np.cross(oMb.translation - stance.origin, force)
            w = np.r_[force, torque]
            assert giwc(contacts, stance.origin).margin(w) == pytest.approx(margin, abs=1e-6)
            models.append(ForceModel.of(contacts, stance.origin))
            wrenches.append(w)
            margins.append(margin)
    delta, margins = lp_margin(models, wrenches), np.array(margins)
    clear = np.abs(margins) > 1e-6
    assert ((delta >= 0) == (margins >= 0))[clear].all()
    assert (margins < 0).any() and (margins > 0).any()  # both sides exercised
    smallest, when = report.smallest_margin
    assert smallest == margins.min() and when in solution.t
