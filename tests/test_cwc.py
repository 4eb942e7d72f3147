"""Tests of :mod:`planner.cwc` against independent oracles.

The oracles never use the closed form: a linear program over four corner forces
in their friction pyramids (scipy's HiGHS), the double-description method
(pycddlib) applied to the corner-force generators, direct sums of corner forces
and torques, and pinocchio's spatial algebra for frame changes.
"""

import os
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.optimize import linprog

from planner.cwc import ROW_NAMES, ContactWrenchCone
from planner.wrench import wrench_transform

LP_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
LP_BATCH = 500  # independent LPs solved as one block-diagonal LP
N_RANDOM = 2000  # random wrenches per cone
N_RAYS = 250  # boundary points per cone, each pushed inside and outside
PUSH = 1e-6  # relative push across the boundary
RAY_MAX = 1e3

# (half_length, half_width, mu, center): HALF sizes of the sole rectangle, in m.
SHAPES = {
    "talos": (0.10, 0.065, 0.8, (0.0, 0.0)),
    "planning": (0.07, 0.0455, 0.4, (0.0, 0.0)),
    "square": (0.05, 0.05, 1.2, (0.0, 0.0)),
    "thin": (0.15, 0.02, 0.3, (0.0, 0.0)),
    "offset": (0.10, 0.05, 0.6, (0.03, -0.01)),
}
CONES = [(shape, friction) for shape in SHAPES for friction in ("pyramid", "inscribed")]


def make_cone(shape: str, friction: str = "pyramid") -> ContactWrenchCone:
    X, Y, mu, center = SHAPES[shape]
    return ContactWrenchCone(X, Y, mu, friction=friction, center=center)


# ----------------------------------------------------------------------------
# Corner-force oracle
# ----------------------------------------------------------------------------


@dataclass
class CornerModel:
    """Four corner forces in friction pyramids, independent of the closed form.

    ``G @ f`` is the wrench at the contact frame origin of the stacked corner
    forces ``f`` (12,), ``A @ f <= 0`` the pyramid inequalities (16 rows),
    ``corners`` the corner positions (4, 3) and ``slope`` the pyramid slope.
    """

    G: np.ndarray
    A: np.ndarray
    corners: np.ndarray
    slope: float

    @classmethod
    def of(cls, shape: str, friction: str = "pyramid") -> "CornerModel":
        X, Y, mu, (cx, cy) = SHAPES[shape]
        slope = mu if friction == "pyramid" else mu / np.sqrt(2.0)
        corners = np.array(
            [[cx + X, cy + Y, 0], [cx + X, cy - Y, 0], [cx - X, cy - Y, 0], [cx - X, cy + Y, 0]]
        )
        G = np.zeros((6, 12))
        A = np.zeros((16, 12))
        for i, corner in enumerate(corners):
            for k, e in enumerate(np.eye(3)):
                G[:3, 3 * i + k] = e
                G[3:, 3 * i + k] = np.cross(corner, e)
            A[4 * i : 4 * i + 4, 3 * i : 3 * i + 3] = [
                [1, 0, -slope],
                [-1, 0, -slope],
                [0, 1, -slope],
                [0, -1, -slope],
            ]
        return cls(G, A, corners, slope)

    def generators(self) -> np.ndarray:
        """Wrenches (6, 16) of the pyramid edges at each corner."""
        s = self.slope
        edges = [np.array([ex, ey, 1.0]) for ex, ey in [(s, s), (s, -s), (-s, -s), (-s, s)]]
        cols = []
        for i in range(4):
            for edge in edges:
                f = np.zeros(12)
                f[3 * i : 3 * i + 3] = edge
                cols.append(self.G @ f)
        return np.array(cols).T

    def uniform_wrench(self) -> np.ndarray:
        """Wrench of equal vertical corner forces summing to fz = 1 (interior)."""
        return self.G @ np.tile([0.0, 0.0, 0.25], 4)

    def random_forces(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Corner forces (n, 4, 3) inside the pyramids."""
        fz = rng.uniform(0.0, 1.0, (n, 4))
        ft = rng.uniform(-1.0, 1.0, (n, 4, 2)) * self.slope * fz[..., None]
        return np.concatenate([ft, fz[..., None]], axis=-1)


def _solve_blocks(c, A_ub, b_ub, A_eq, b_eq, bounds):
    res = linprog(c, A_ub, b_ub, A_eq, b_eq, bounds=bounds, method="highs", options=LP_OPTIONS)
    assert res.status == 0, res.message
    return res.x


def lp_margin(model: CornerModel, W: np.ndarray) -> np.ndarray:
    """Largest delta such that corner forces with ``A f + delta <= 0`` make each wrench.

    ``W`` in the cone iff delta* >= 0. The LPs of a batch are independent blocks
    of one LP: maximizing the sum of the deltas maximizes each delta.
    """
    out = []
    for start in range(0, len(W), LP_BATCH):
        Wb = W[start : start + LP_BATCH]
        K = len(Wb)
        eye = sp.identity(K, format="csr")
        A_ub = sp.hstack([sp.kron(eye, model.A), sp.kron(eye, np.ones((16, 1)))]).tocsr()
        A_eq = sp.hstack([sp.kron(eye, model.G), sp.csr_matrix((6 * K, K))]).tocsr()
        c = np.r_[np.zeros(12 * K), -np.ones(K)]
        x = _solve_blocks(c, A_ub, np.zeros(16 * K), A_eq, Wb.ravel(), (None, None))
        out.append(x[12 * K :])
    return np.concatenate(out)


def lp_ray(model: CornerModel, w0: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Largest t <= RAY_MAX with ``w0 + t d`` a sum of corner forces, for each row d of D."""
    K = len(D)
    eye = sp.identity(K, format="csr")
    A_ub = sp.hstack([sp.kron(eye, model.A), sp.csr_matrix((16 * K, K))]).tocsr()
    A_eq = sp.hstack([sp.kron(eye, model.G), sp.block_diag([-d[:, None] for d in D])]).tocsr()
    c = np.r_[np.zeros(12 * K), -np.ones(K)]
    bounds = [(None, None)] * (12 * K) + [(0.0, RAY_MAX)] * K
    x = _solve_blocks(c, A_ub, np.zeros(16 * K), A_eq, np.tile(w0, K), bounds)
    return x[12 * K :]


def lp_yaw_bounds(model: CornerModel, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min and max tz over corner forces making (fx, fy, fz, tx, ty) of each wrench."""
    K = len(W)
    eye = sp.identity(K, format="csr")
    A_ub = sp.kron(eye, model.A).tocsr()
    A_eq = sp.kron(eye, model.G[:5]).tocsr()
    c = np.tile(model.G[5], K)
    bounds = (None, None)
    lo = _solve_blocks(c, A_ub, np.zeros(16 * K), A_eq, W[:, :5].ravel(), bounds)
    hi = _solve_blocks(-c, A_ub, np.zeros(16 * K), A_eq, W[:, :5].ravel(), bounds)
    return lo.reshape(K, 12) @ model.G[5], hi.reshape(K, 12) @ model.G[5]


def random_wrenches(shape: str, slope: float, rng: np.random.Generator, n: int) -> np.ndarray:
    """Wrenches at the frame origin, spread around the cone (about a third inside)."""
    X, Y, _, (cx, cy) = SHAPES[shape]
    fz = rng.uniform(-0.05, 1.0, n)
    u = rng.uniform(-1.1, 1.1, (n, 5))
    fx, fy = u[:, 0] * slope * fz, u[:, 1] * slope * fz
    tx = u[:, 2] * Y * fz + cy * fz
    ty = u[:, 3] * X * fz - cx * fz
    tz = 0.6 * u[:, 4] * slope * (X + Y) * fz + cx * fy - cy * fx
    W = np.stack([fx, fy, fz, tx, ty, tz], axis=-1)
    generic = rng.random(n) < 0.1
    W[generic] = rng.normal(size=(generic.sum(), 6)) * [1, 1, 1, X, X, X]
    return W


@dataclass
class OracleData:
    W: np.ndarray  # random wrenches
    delta: np.ndarray  # LP margins
    inner: np.ndarray  # wrenches just inside the boundary
    outer: np.ndarray  # wrenches just outside
    delta_inner: np.ndarray
    delta_outer: np.ndarray
    seconds: float


_ORACLE_CACHE: dict[tuple[str, str], OracleData] = {}


def oracle_data(shape: str, friction: str) -> OracleData:
    """Random and near-boundary wrenches with their LP margins (computed once)."""
    key = (shape, friction)
    if key not in _ORACLE_CACHE:
        start = time.perf_counter()
        model = CornerModel.of(shape, friction)
        rng = np.random.default_rng(CONES.index(key))
        W = random_wrenches(shape, model.slope, rng, N_RANDOM)
        X, Y = SHAPES[shape][:2]
        w0, s = model.uniform_wrench(), model.slope
        D = rng.normal(size=(2 * N_RAYS, 6)) * [s, s, 1, Y, X, s * (X + Y)]
        t = lp_ray(model, w0, D)
        keep = t < 0.5 * RAY_MAX  # rays inside the cone hit the bound
        t, D = t[keep][:N_RAYS], D[keep][:N_RAYS]
        assert len(t) == N_RAYS
        inner = w0 + ((1 - PUSH) * t)[:, None] * D
        outer = w0 + ((1 + PUSH) * t)[:, None] * D
        delta = lp_margin(model, np.concatenate([W, inner, outer]))
        _ORACLE_CACHE[key] = OracleData(
            W,
            delta[:N_RANDOM],
            inner,
            outer,
            delta[N_RANDOM : N_RANDOM + N_RAYS],
            delta[N_RANDOM + N_RAYS :],
            time.perf_counter() - start,
        )
    return _ORACLE_CACHE[key]


# ----------------------------------------------------------------------------
# Agreement with the LP oracle
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(("shape", "friction"), CONES)
def test_random_wrenches_agree_with_lp(shape, friction):
    cone, data = make_cone(shape, friction), oracle_data(shape, friction)
    expected = data.delta >= 0.0
    agree = cone.contains(data.W) == expected
    print(
        f"{shape}/{friction}: {agree.sum()}/{len(agree)} random agree "
        f"({expected.mean():.0%} inside), LPs {data.seconds:.2f} s"
    )
    assert agree.all(), data.W[~agree]
    assert 0.2 < expected.mean() < 0.6  # the sample exercises both sides


@pytest.mark.parametrize(("shape", "friction"), CONES)
def test_near_boundary_wrenches_agree_with_lp(shape, friction):
    cone, data = make_cone(shape, friction), oracle_data(shape, friction)
    # By convexity the pushed points are inside / outside; the margin LP confirms it.
    assert (data.delta_inner > 0.0).all()
    assert (data.delta_outer < 0.0).all()
    inner_ok, outer_ok = cone.contains(data.inner), ~cone.contains(data.outer)
    print(f"{shape}/{friction}: {inner_ok.sum() + outer_ok.sum()}/{2 * N_RAYS} near-boundary agree")
    assert inner_ok.all(), data.inner[~inner_ok]
    assert outer_ok.all(), data.outer[~outer_ok]
    # The boundary points really are on the boundary of the closed form.
    boundary = 0.5 * (data.inner + data.outer)
    scale = np.abs(cone.face_matrix()).sum(axis=1) * np.abs(boundary).max(axis=1, keepdims=True)
    relative = cone.margins(boundary) / scale
    assert np.allclose(relative.min(axis=1), 0.0, atol=1e-12)
    # and the sample reaches every facet
    assert (np.bincount(relative.argmin(axis=1), minlength=16) > 0).all()


@pytest.mark.parametrize("shape", ["talos", "offset"])
def test_yaw_bounds_agree_with_lp(shape):
    cone, model = make_cone(shape), CornerModel.of(shape)
    rng = np.random.default_rng(7)
    forces = model.random_forces(rng, 200).reshape(200, 12)
    W = forces @ model.G.T
    tz_min, tz_max = cone.yaw_bounds(W)
    lp_min, lp_max = lp_yaw_bounds(model, W)
    assert np.allclose(tz_min, lp_min, atol=1e-9)
    assert np.allclose(tz_max, lp_max, atol=1e-9)


# ----------------------------------------------------------------------------
# Sensitivity: plausible mistakes are detected by the oracle
# ----------------------------------------------------------------------------


def _disagreements(U: np.ndarray, W: np.ndarray, delta: np.ndarray) -> int:
    return int(((W @ U.T <= 0.0).all(axis=1) != (delta >= 0.0)).sum())


def test_full_sizes_are_detected():
    X, Y, mu, _ = SHAPES["talos"]
    data = oracle_data("talos", "pyramid")
    assert _disagreements(ContactWrenchCone(2 * X, 2 * Y, mu).face_matrix(), data.W, data.delta)


def test_swapped_sizes_are_detected():
    X, Y, mu, _ = SHAPES["talos"]
    data = oracle_data("talos", "pyramid")
    assert _disagreements(ContactWrenchCone(Y, X, mu).face_matrix(), data.W, data.delta)


def test_ankle_wrench_needs_the_lever_arm():
    """Sole cone applied to ankle wrenches is wrong; the transformed cone is right."""
    cone, data = make_cone("talos"), oracle_data("talos", "pyramid")
    h = 0.1  # ankle 10 cm above the sole: the sole is at (0, 0, -h) in the ankle frame
    sole_in_ankle = np.array([0.0, 0.0, -h])
    W_ankle = data.W.copy()
    W_ankle[:, 3:] += np.cross(sole_in_ankle, data.W[:, :3])  # moment about the ankle
    assert _disagreements(cone.face_matrix(), W_ankle, data.delta) > 0
    U_ankle = cone.face_matrix_in(np.eye(3), sole_in_ankle)
    assert _disagreements(U_ankle, W_ankle, data.delta) == 0


def test_inconsistent_friction_slope_is_detected():
    """Inscribed friction rows with the pyramid's yaw rows (mixed slopes) are wrong."""
    data = oracle_data("talos", "inscribed")
    U = make_cone("talos", "inscribed").face_matrix().copy()
    U[8:] = make_cone("talos", "pyramid").face_matrix()[8:]
    assert _disagreements(U, data.W, data.delta) > 0


# ----------------------------------------------------------------------------
# Double description and generators
# ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cdd():
    try:
        import cdd
    except ImportError as exc:
        if os.environ.get("CI") == "true":
            pytest.fail(f"pycddlib is required in CI: {exc}")
        pytest.skip(f"pycddlib is not installed: {exc}")
    return cdd


def _facets(cdd, V: np.ndarray) -> np.ndarray:
    """Face matrix (rows normalized) of the cone spanned by the columns of V."""
    mat = cdd.matrix_from_array(
        np.hstack([np.zeros((V.shape[1], 1)), V.T]), rep_type=cdd.RepType.GENERATOR
    )
    H = cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat))
    assert not H.lin_set
    array = np.array(H.array)
    assert np.allclose(array[:, 0], 0.0)
    U = -array[:, 1:]  # cdd: 0 <= b + A x, here U x <= 0 with U = -A
    return U / np.linalg.norm(U, axis=1, keepdims=True)


def _same_rows(U1: np.ndarray, U2: np.ndarray) -> bool:
    """Equal up to row order and positive scale."""
    U1 = U1 / np.linalg.norm(U1, axis=1, keepdims=True)
    U2 = U2 / np.linalg.norm(U2, axis=1, keepdims=True)
    if U1.shape != U2.shape:
        return False
    dist = np.linalg.norm(U1[:, None] - U2[None], axis=-1)
    match = dist.argmin(axis=1)
    return bool(np.all(dist.min(axis=1) < 1e-9) and len(set(match)) == len(match))


@pytest.mark.parametrize(("shape", "friction"), CONES)
def test_face_matrix_matches_double_description(cdd, shape, friction):
    cone, model = make_cone(shape, friction), CornerModel.of(shape, friction)
    facets = _facets(cdd, model.generators())
    assert facets.shape == (16, 6)
    assert _same_rows(cone.face_matrix(), facets)


def test_transformed_face_matrix_matches_double_description(cdd):
    cone = make_cone("offset", "inscribed")
    placement = pin.SE3(pin.exp3(np.array([0.3, -0.2, 1.1])), np.array([0.4, -0.3, 0.9]))
    R, p = placement.rotation, placement.translation
    facets = _facets(cdd, cone.span_matrix_in(R, p))
    assert _same_rows(cone.face_matrix_in(R, p), facets)


@pytest.mark.parametrize(("shape", "friction"), CONES)
def test_span_matrix_is_the_corner_generators(shape, friction):
    cone, model = make_cone(shape, friction), CornerModel.of(shape, friction)
    V = cone.span_matrix()
    assert V.shape == (6, 16)
    assert np.allclose(V, model.generators(), atol=1e-15)
    assert (cone.face_matrix() @ V <= 1e-12).all()
    # every generator is an extreme ray: it lies on at least 5 facets
    assert ((np.abs(cone.face_matrix() @ V) < 1e-12).sum(axis=0) >= 5).all()


def test_inscribed_pyramid_is_inside_the_circular_cone():
    X, Y, mu, _ = SHAPES["talos"]
    inscribed, pyramid = make_cone("talos", "inscribed"), make_cone("talos", "pyramid")
    V = inscribed.span_matrix()
    assert np.allclose(np.hypot(V[0], V[1]), mu * V[2])
    assert pyramid.contains(V.T, tol=1e-12).all()
    assert inscribed.friction_slope == pytest.approx(mu / np.sqrt(2))
    same = ContactWrenchCone(X, Y, mu / np.sqrt(2)).face_matrix()
    assert np.allclose(inscribed.face_matrix(), same, rtol=0, atol=1e-15)


# ----------------------------------------------------------------------------
# Row names, CoP, yaw by-products
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("wrench", "violated"),
    [
        ((1.1 * 0.8, 0, 1, 0, 0, 0), {"friction +x"}),
        ((-1.1 * 0.8, 0, 1, 0, 0, 0), {"friction -x"}),
        ((0, 1.1 * 0.8, 1, 0, 0, 0), {"friction +y"}),
        ((0, -1.1 * 0.8, 1, 0, 0, 0), {"friction -y"}),
        ((0, 0, 1, 0, -1.1 * 0.10, 0), {"CoP +x"}),  # CoP x = 0.11 past the toe
        ((0, 0, 1, 0, 1.1 * 0.10, 0), {"CoP -x"}),
        ((0, 0, 1, 1.1 * 0.065, 0, 0), {"CoP +y"}),  # CoP y = 0.0715 past the left edge
        ((0, 0, 1, -1.1 * 0.065, 0, 0), {"CoP -y"}),
        ((0, 0, 1, 0, 0, -1.1 * 0.8 * 0.165), {f"yaw-min {k}" for k in range(1, 5)}),
        ((0, 0, 1, 0, 0, 1.1 * 0.8 * 0.165), {f"yaw-max {k}" for k in range(1, 5)}),
    ],
)
def test_row_names_describe_the_violated_condition(wrench, violated):
    cone = make_cone("talos")
    names = np.array(cone.row_names())
    assert set(names[cone.margins(np.array(wrench, dtype=float)) < 0]) == violated


def test_row_names():
    cone = make_cone("talos")
    assert cone.row_names() == ROW_NAMES == ContactWrenchCone.ROW_NAMES
    assert len(ROW_NAMES) == len(set(ROW_NAMES)) == cone.face_matrix().shape[0]


@pytest.mark.parametrize("shape", ["talos", "offset"])
def test_cop_is_the_pressure_weighted_corner_average(shape):
    cone, model = make_cone(shape), CornerModel.of(shape)
    forces = model.random_forces(np.random.default_rng(3), 100)
    W = forces.reshape(100, 12) @ model.G.T
    fz = forces[..., 2]
    expected = (fz[..., None] * model.corners[None, :, :2]).sum(axis=1) / fz.sum(axis=1)[:, None]
    assert np.allclose(cone.cop(W), expected, atol=1e-14)
    assert cone.contains(W, tol=1e-12).all()


def _paper_safe_yaw_and_slack(cone: ContactWrenchCone, w: np.ndarray):
    """Paper's sgn/min and max forms, for a wrench at the rectangle centre."""
    X, Y, mu = cone.half_length, cone.half_width, cone.friction_slope
    fx, fy, fz, tx, ty = np.moveaxis(w[..., :5], -1, 0)
    safe = np.sign(-fx * tx) * np.minimum(Y * np.abs(fx), mu * np.abs(tx)) + np.sign(
        -fy * ty
    ) * np.minimum(X * np.abs(fy), mu * np.abs(ty))
    slack = (
        mu * (X + Y) * fz
        - np.maximum(Y * np.abs(fx), mu * np.abs(tx))
        - np.maximum(X * np.abs(fy), mu * np.abs(ty))
    )
    return safe, slack


cone_params = st.builds(
    ContactWrenchCone,
    st.floats(0.01, 0.3),
    st.floats(0.01, 0.3),
    st.floats(0.1, 1.5),
    friction=st.sampled_from(["pyramid", "inscribed"]),
)


@settings(max_examples=100, deadline=None)
@given(cone=cone_params, w=hnp.arrays(np.float64, (20, 6), elements=st.floats(-2, 2)))
def test_safe_yaw_and_slack_match_the_paper(cone, w):
    tz_min, tz_max = cone.yaw_bounds(w)
    safe, slack = _paper_safe_yaw_and_slack(cone, w)
    assert np.allclose(cone.safe_yaw(w), safe, atol=1e-12)
    assert np.allclose(cone.yaw_slack(w), slack, atol=1e-12)
    assert np.allclose(cone.yaw_slack(w), 0.5 * (tz_max - tz_min), atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    cone=cone_params,
    center=hnp.arrays(np.float64, 2, elements=st.floats(-0.1, 0.1)),
    lam=hnp.arrays(np.float64, (10, 16), elements=st.floats(0, 1)),
)
def test_yaw_of_cone_wrenches_lies_in_bounds(cone, center, lam):
    cone = ContactWrenchCone(cone.half_length, cone.half_width, cone.mu, cone.friction, center)
    W = lam @ cone.span_matrix().T
    tz_min, tz_max = cone.yaw_bounds(W)
    safe = cone.safe_yaw(W)
    assert (tz_min <= W[:, 5] + 1e-12).all() and (W[:, 5] <= tz_max + 1e-12).all()
    assert (tz_min <= safe + 1e-12).all() and (safe <= tz_max + 1e-12).all()
    assert np.allclose(safe, 0.5 * (tz_min + tz_max))
    assert (cone.yaw_slack(W) >= -1e-12).all()
    W_safe = W.copy()
    W_safe[:, 5] = safe
    assert cone.contains(W_safe, tol=1e-12).all()


# ----------------------------------------------------------------------------
# Vectorized API
# ----------------------------------------------------------------------------

wrench_arrays = hnp.array_shapes(min_dims=0, max_dims=3, max_side=4).flatmap(
    lambda shape: hnp.arrays(np.float64, (*shape, 6), elements=st.floats(-2, 2))
)


@settings(max_examples=200, deadline=None)
@given(
    cone=cone_params,
    center=hnp.arrays(np.float64, 2, elements=st.floats(-0.1, 0.1)),
    W=wrench_arrays,
    tol=st.floats(0, 0.5),
)
def test_vectorized_api(cone, center, W, tol):
    cone = ContactWrenchCone(cone.half_length, cone.half_width, cone.mu, cone.friction, center)
    batch = W.shape[:-1]
    margins = cone.margins(W)
    assert margins.shape == (*batch, 16)
    assert np.allclose(margins, -(W @ cone.face_matrix().T))
    assert np.array_equal(cone.rows(W), -margins)
    contains = cone.contains(W, tol)
    assert contains.shape == batch
    assert np.array_equal(contains, np.all(margins >= -tol, axis=-1))
    tz_min, tz_max = cone.yaw_bounds(W)
    assert tz_min.shape == tz_max.shape == cone.safe_yaw(W).shape == cone.yaw_slack(W).shape
    assert tz_min.shape == batch
    assert cone.cop(W).shape == (*batch, 2)
    for index in np.ndindex(batch):  # element-wise equals batched
        w = W[index]
        assert cone.contains(w, tol) == contains[index]
        assert np.array_equal(cone.margins(w), margins[index])
        assert cone.yaw_bounds(w)[0] == tz_min[index]
    assert cone.contains(W[None, None], tol).shape == (1, 1, *batch)
    # tz between the bounds together with the friction and CoP rows is membership
    in_cone = np.all(margins[..., :8] >= 0, axis=-1) & (tz_min <= W[..., 5]) & (W[..., 5] <= tz_max)
    assert np.array_equal(in_cone, cone.contains(W))


def test_cop_of_zero_or_pulling_normal_force_is_nan():
    w = np.array([[0, 0, 0, 0.1, 0, 0], [0, 0, 1, 0.01, -0.02, 0], [0, 0, -1, 0.01, -0.02, 0]])
    cop = make_cone("talos").cop(w)
    assert np.isnan(cop[[0, 2]]).all()
    assert np.allclose(cop[1], [0.02, 0.01])


def test_bad_wrench_shape_raises():
    with pytest.raises(ValueError, match="w must"):
        make_cone("talos").contains(np.zeros(5))


# ----------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------

GOOD = {"half_length": 0.1, "half_width": 0.05, "mu": 0.7}


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("half_length", 0.0),
        ("half_length", -0.1),
        ("half_length", float("nan")),
        ("half_length", float("inf")),
        ("half_width", 0.0),
        ("half_width", float("nan")),
        ("mu", 0.0),
        ("mu", -0.5),
        ("mu", float("inf")),
        ("mu", "high"),
        ("mu", None),
        ("friction", "cone"),
        ("friction", "Pyramid"),
        ("center", (float("nan"), 0.0)),
        ("center", (0.1, 0.2, 0.3)),
        ("center", "left"),
    ],
)
def test_bad_parameters_raise(name, value):
    with pytest.raises(ValueError, match=name):
        ContactWrenchCone(**{**GOOD, name: value})


@pytest.mark.parametrize(
    ("scale", "mu", "name"), [(0.0, None, "scale"), (np.nan, None, "scale"), (0.7, -0.4, "mu")]
)
def test_bad_scaled_parameters_raise(scale, mu, name):
    with pytest.raises(ValueError, match=name):
        make_cone("talos").scaled(scale, mu=mu)


def test_scaled_planning_cone_is_inside():
    true = make_cone("offset")
    planning = true.scaled(0.7, mu=0.4)
    assert planning.half_length == pytest.approx(0.07)
    assert planning.half_width == pytest.approx(0.035)
    assert planning.mu == 0.4 and planning.friction == true.friction
    assert np.array_equal(planning.center, true.center)
    assert true.contains(planning.span_matrix().T, tol=1e-12).all()
    assert true.scaled(0.5).mu == true.mu
    assert repr(planning).startswith("ContactWrenchCone(half_length=0.06")
    with pytest.raises(AttributeError):
        planning.mu = 0.8  # the matrices are computed once: parameters are read-only


# ----------------------------------------------------------------------------
# CasADi
# ----------------------------------------------------------------------------


@pytest.mark.parametrize("sym", [ca.SX, ca.MX])
def test_rows_on_casadi_symbols(sym):
    cone = make_cone("offset", "inscribed")
    w = sym.sym("w", 6)
    rows = cone.rows(w)
    assert isinstance(rows, sym) and rows.shape == (16, 1)
    f = ca.Function("cwc_rows", [w], [rows])
    for w_num in np.random.default_rng(1).normal(size=(20, 6)):
        assert np.allclose(np.array(f(w_num)).ravel(), cone.face_matrix() @ w_num, atol=1e-15)


def test_rows_on_casadi_dm():
    cone = make_cone("talos")
    w = np.array([0.1, -0.2, 1.0, 0.01, 0.02, -0.03])
    rows = cone.rows(ca.DM(w))
    assert isinstance(rows, ca.DM)
    assert np.allclose(np.array(rows).ravel(), cone.face_matrix() @ w)


# ----------------------------------------------------------------------------
# Frame changes
# ----------------------------------------------------------------------------


def _random_placements(n: int) -> list[pin.SE3]:
    rng = np.random.default_rng(11)
    return [pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3)) for _ in range(n)]


def test_wrench_transform_is_pinocchio_act():
    rng = np.random.default_rng(5)
    for M in _random_placements(10):
        w = rng.normal(size=6)
        expected = M.act(pin.Force(w[:3], w[3:])).vector
        assert np.allclose(wrench_transform(M.rotation, M.translation) @ w, expected)
        assert np.allclose(wrench_transform(M.rotation, M.translation), M.dualAction)


@pytest.mark.parametrize("shape", ["talos", "offset"])
def test_face_matrix_in_matches_pinocchio(shape):
    cone = make_cone(shape, "inscribed")
    U = cone.face_matrix()
    for M in _random_placements(10):  # M = placement of the contact frame in frame A
        # w_C = M.actInv(w_A): column k is the image of the k-th unit wrench
        to_contact = np.array([M.actInv(pin.Force(e[:3], e[3:])).vector for e in np.eye(6)]).T
        U_A = cone.face_matrix_in(M.rotation, M.translation)
        assert np.allclose(U_A, U @ to_contact, atol=1e-12)
        V_A = cone.span_matrix_in(M.rotation, M.translation)
        act = [M.act(pin.Force(g[:3], g[3:])).vector for g in cone.span_matrix().T]
        assert np.allclose(V_A, np.array(act).T, atol=1e-12)
        assert np.allclose(U_A @ V_A, U @ cone.span_matrix(), atol=1e-12)


@pytest.mark.parametrize("shape", ["talos", "offset"])
def test_face_matrix_in_with_direct_corner_forces(shape):
    """Corner forces summed directly in another frame A, at A's origin.

    Not a membership test (the cone is symmetric under (f, tau) -> (f, -tau),
    so a flipped lever arm could pass one): the row values must be identical.
    """
    cone, model = make_cone(shape), CornerModel.of(shape)
    forces = model.random_forces(np.random.default_rng(2), 50)
    forces[-1] = 0.0
    forces[-1, 1] = [model.slope, -model.slope, 1.0]  # one generator: on the boundary
    h = 0.1
    placements = [(np.eye(3), np.array([0.0, 0.0, -h]))] + [
        (M.rotation, M.translation) for M in _random_placements(5)
    ]
    for R, p in placements:  # (R, p): placement of the contact frame in A
        U_A = cone.face_matrix_in(R, p)
        for f in forces:
            w_C = np.concatenate([f.sum(axis=0), np.cross(model.corners, f).sum(axis=0)])
            points, f_A = model.corners @ R.T + p, f @ R.T
            w_A = np.concatenate([f_A.sum(axis=0), np.cross(points, f_A).sum(axis=0)])
            assert np.allclose(U_A @ w_A, cone.face_matrix() @ w_C, atol=1e-12)
            assert (U_A @ w_A <= 1e-12).all()
        # the last wrench is the generator's: on the boundary of the transformed cone too
        assert np.isclose((U_A @ w_A).max(), 0.0, atol=1e-12)
    # an ankle wrench of a single corner force: direct moment about the ankle
    f = np.array([model.slope, -model.slope, 1.0])
    corner = model.corners[1]
    w_ankle = np.concatenate([f, np.cross(corner - [0, 0, h], f)])
    U_ankle = cone.face_matrix_in(np.eye(3), [0.0, 0.0, -h])
    assert np.isclose((U_ankle @ w_ankle).max(), 0.0, atol=1e-12)
    flipped = cone.face_matrix_in(np.eye(3), [0.0, 0.0, h])
    assert (flipped @ w_ankle).max() > 1e-3
