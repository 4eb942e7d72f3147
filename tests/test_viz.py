"""Viewer scenes, overlay geometry, plots and the `view`/`plot` commands.

Everything runs on a synthetic Talos motion (no solver needed): the base and legs
stay in the reference posture while the torso, head and arms swing, so that some
links move and others do not; both feet carry the weight with a moving CoP, and the
right foot is off the ground in the middle phase. Expected values are computed here
independently (pinocchio numerics, the CWC formulas written out) and compared with
what the figures and the HTML scene hold.
"""

from __future__ import annotations

import base64
import math
import re
import urllib.request
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from conftest import synthetic_solution

import planner
import problems
import robots
from planner import viz
from planner.cli import main
from planner.errors import ViewerError
from planner.solution import Solution
from planner.viz import geometry, meshcat_viewer, plots, server, wire, wrench_metrics

DURATION = 2.0
KNOTS = 41
PHASE_KNOTS = [0, 14, 26]
SWING = slice(PHASE_KNOTS[1] + 1, PHASE_KNOTS[2])  # right foot inactive strictly inside phase 2
def scene_commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a static page, decoded."""
    block = html.split("var commands = [", 1)[1].split("];", 1)[0]
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', block)]


@pytest.fixture(scope="module")
def robot() -> robots.Robot:
    return robots.load("talos")


@pytest.fixture(scope="module")
def solution(robot: robots.Robot) -> Solution:
    return synthetic_solution(robot, KNOTS, DURATION, PHASE_KNOTS)


@pytest.fixture(scope="module")
def html(solution: Solution, robot: robots.Robot) -> str:
    return viz.static_html(solution, robot)


@pytest.fixture(scope="module")
def commands(html: str) -> list[dict]:
    return scene_commands(html)


@pytest.fixture(scope="module")
def clips(commands: list[dict]) -> dict[str, dict[str, dict]]:
    """``{node path: {track name: track}}`` of the scene's animation."""
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    return {
        a["path"]: {track["name"]: track for track in a["clip"]["tracks"]} for a in animation["animations"]
    }


def track_value(track: dict, time: float) -> list:
    (key,) = [k for k in track["keys"] if abs(k["time"] / meshcat_viewer.FPS - time) < 1e-9]
    return key["value"]


def geometry_placements(robot: robots.Robot, q: np.ndarray) -> list[list[pin.SE3]]:
    """World placements of every visual geometry at each configuration, [knot][geometry]."""
    data, gdata = robot.model.createData(), robot.visual_model.createData()
    out = []
    for qk in q:
        pin.forwardKinematics(robot.model, data, qk)
        pin.updateGeometryPlacements(robot.model, data, robot.visual_model, gdata)
        out.append([M.copy() for M in gdata.oMg])
    return out


# ------------------------------------------------------------------- static HTML
def test_static_html_holds_every_visual_mesh_and_is_self_contained(robot, html, commands):
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    for g in robot.visual_model.geometryObjects:
        path = f"/meshcat/{meshcat_viewer.ROBOT_NODE}/visuals/{g.name}"
        assert path in objects, f"no mesh for {g.name}"
        if Path(g.meshPath).is_file():
            (mesh,) = objects[path]["geometries"]
            assert mesh["format"] == "stl"
            assert mesh["data"].data == Path(g.meshPath).read_bytes()
    assert "new MeshCat.Viewer" in html
    assert re.search(r"<(script|link|img)\b[^>]*\b(src|href)=", html) is None, "external resource"


def test_animation_has_one_clip_per_moving_link(robot, solution, clips):
    placements = geometry_placements(robot, solution.q)
    moving, still = set(), set()
    for i, g in enumerate(robot.visual_model.geometryObjects):
        path = f"/meshcat/{meshcat_viewer.ROBOT_NODE}/visuals/{g.name}"
        poses = np.array([p[i].homogeneous for p in placements])
        (moving if np.ptp(poses, axis=0).max() > 1e-9 else still).add(path)
    assert moving and still, "the synthetic motion must move some links and not others"
    robot_clips = {p for p in clips if p.startswith(f"/meshcat/{meshcat_viewer.ROBOT_NODE}/")}
    assert robot_clips == moving
    k = 20
    for i, g in enumerate(robot.visual_model.geometryObjects):
        path = f"/meshcat/{meshcat_viewer.ROBOT_NODE}/visuals/{g.name}"
        if path not in moving:
            continue
        tracks = clips[path]
        assert set(tracks) == {".position", ".quaternion"}
        assert tracks[".position"]["keys"][-1]["time"] / meshcat_viewer.FPS == pytest.approx(DURATION)
        M = placements[k][i]
        np.testing.assert_allclose(track_value(tracks[".position"], solution.t[k]), M.translation, atol=1e-9)
        quat = np.array(track_value(tracks[".quaternion"], solution.t[k]))
        expected = pin.Quaternion(M.rotation).coeffs()  # (x, y, z, w), as three.js
        assert abs(quat @ expected) == pytest.approx(1.0, abs=1e-9)


def test_the_animation_loops_and_every_clip_spans_the_motion(commands, clips):
    """Repeating clips stay in step only if each one ends where the motion ends."""
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    assert animation["options"] == {"play": True, "repetitions": math.inf}
    for path, tracks in clips.items():
        for name, track in tracks.items():
            times = [key["time"] / meshcat_viewer.FPS for key in track["keys"]]
            assert times[0] == 0.0 and times[-1] == pytest.approx(DURATION), f"{path} {name}"


def test_keyframe_ghosts_are_translucent_copies(robot, solution, commands):
    ghosts = [c for c in commands if c["type"] == "set_object" and "/keyframes/" in c["path"]]
    assert len(ghosts) == len(solution.keyframes) * len(robot.collision_model.geometryObjects)
    for ghost in ghosts:
        (material,) = ghost["object"]["materials"]
        assert material["transparent"] and material["opacity"] < 0.5


# ----------------------------------------------------------------- overlay geometry
def cop_and_force(robot, solution, k: int, contact: str) -> tuple[np.ndarray, np.ndarray]:
    """CoP and contact force in the world at knot ``k``, by pinocchio's frame placement and
    force transform: the CoP is where the wrench has no moment about horizontal axes (the
    sole flat at its frame's z = 0)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, solution.q[k])
    oMf = data.oMf[robot.model.getFrameId(robot.contacts[contact].frame)]
    w = solution.wrenches[contact][k]
    f, tau = w[:3], w[3:]
    cop = oMf.act(np.array([-tau[1] / f[2], tau[0] / f[2], 0.0]))
    world = oMf.act(pin.Force(f, tau))
    moment_at_cop = world.angular - np.cross(cop, world.linear)
    np.testing.assert_allclose(moment_at_cop[:2], 0.0, atol=1e-9)
    return cop, world.linear


@pytest.mark.parametrize("contact", ["left_foot", "right_foot"])
@pytest.mark.parametrize("k", [0, 10, 33])
def test_cop_and_force_in_world_follow_pinocchio(robot, solution, contact, k):
    cop, force = cop_and_force(robot, solution, k, contact)
    M = geometry.frame_placements(robot.model, solution.q, robot.contacts[contact].frame)
    w = solution.wrenches[contact]
    np.testing.assert_allclose(geometry.cops_world(M, w)[k], cop, atol=1e-12)
    np.testing.assert_allclose(geometry.forces_world(M, w)[k], force, atol=1e-9)


def test_viewer_arrows_follow_the_overlay_geometry(robot, solution, clips):
    scale = geometry.force_scale(robot.mass)
    for contact in solution.contacts:
        force = clips[f"/meshcat/overlays/{contact}/force"]
        cop = clips[f"/meshcat/overlays/{contact}/cop"]
        for k in (0, 10, 30):  # knots with both feet on the ground
            start, vector = cop_and_force(robot, solution, k, contact)
            t = solution.t[k]
            np.testing.assert_allclose(track_value(force[".position"], t), start, atol=1e-12)
            np.testing.assert_allclose(track_value(cop[".position"], t), start, atol=1e-12)
            length = track_value(force[".scale"], t)[2]
            assert length == pytest.approx(scale * np.linalg.norm(vector))
            assert length == pytest.approx(scale * np.linalg.norm(solution.wrenches[contact][k, :3]))
        shown = [track_value(force[".visible"], t) for t in solution.t]
        assert shown == list(solution.active[contact])


def test_arrow_colour_tracks_the_smallest_margin(solution, clips):
    assert list(meshcat_viewer.margin_level([-0.5, -1e-4, 0.0, 0.05, 0.2, 0.9, np.nan])) == [
        0,
        1,
        1,
        1,
        2,
        3,
        0,
    ]
    for contact in solution.contacts:
        cone = wrench_metrics.solution_cone(solution, contact)
        levels = meshcat_viewer.margin_level(wrench_metrics.smallest_margin(cone, solution.wrenches[contact]))
        for i in range(len(meshcat_viewer.MARGIN_COLOURS)):
            track = clips[f"/meshcat/overlays/{contact}/force/level{i}"][".visible"]
            assert [track_value(track, t) for t in solution.t] == list(levels == i)
    assert len(set(levels)) > 1, "the synthetic wrenches should use several colours"


def test_friction_pyramid_and_rectangle():
    np.testing.assert_allclose(
        geometry.rectangle(0.1, 0.05)[:, :2], [[0.1, 0.05], [0.1, -0.05], [-0.1, -0.05], [-0.1, 0.05]]
    )
    segments = geometry.friction_pyramid(0.5, 0.2).reshape(-1, 2, 3)
    assert len(segments) == 8
    for a, b in segments[:4]:  # edges from the apex: |fx| = |fy| = mu fz
        np.testing.assert_allclose(a, 0.0)
        np.testing.assert_allclose(np.abs(b[:2]) / b[2], 0.5)


def test_sampled_configurations_stay_on_the_lie_group(robot, solution):
    times = np.linspace(0.0, DURATION, 97)
    q = geometry.sample_configurations(robot.model, solution.t, solution.q, times)
    np.testing.assert_allclose(np.linalg.norm(q[:, 3:7], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(q[0], solution.q[0])
    np.testing.assert_allclose(q[-1], solution.q[-1], atol=1e-12)
    mid = 0.5 * (solution.t[3] + solution.t[4])
    (q_mid,) = geometry.sample_configurations(robot.model, solution.t, solution.q, [mid])
    np.testing.assert_allclose(q_mid, pin.interpolate(robot.model, solution.q[3], solution.q[4], 0.5))


# -------------------------------------------------------------------- CWC metrics
def test_normalized_margins_are_one_at_the_centre_and_zero_on_the_faces():
    cone = wrench_metrics.cone_from_spec({"half_length": 0.1, "half_width": 0.05, "mu": 0.5})
    np.testing.assert_allclose(cone.normalized_margins([[0, 0, 100.0, 0, 0, 0]]), 1.0)
    on_faces = np.array([[50.0, 0, 100, 0, 0, 0], [0, 0, 100, 0, -10.0, 0], [0, 0, 100, 5.0, 0, 0]])
    np.testing.assert_allclose(wrench_metrics.smallest_margin(cone, on_faces), 0.0, atol=1e-12)
    rng = np.random.default_rng(0)
    w = rng.normal(size=(200, 6)) * [30, 30, 10, 5, 5, 3] + [0, 0, 100, 0, 0, 0]
    m = wrench_metrics.smallest_margin(cone, w)
    assert np.array_equal(m >= 0, cone.contains(w))
    assert np.isnan(wrench_metrics.smallest_margin(cone, [[0, 0, 0.0, 0, 0, 0]])).all()


# -------------------------------------------------------------------------- plots
def expected_cwc_lines(solution: Solution, contact: str) -> dict[str, np.ndarray]:
    """The plotted quantities, from the CWC formulas written out (README, "The Contact Wrench Cone")."""
    spec = solution.cones[contact]
    X, Y, mu = spec["half_length"], spec["half_width"], spec["mu"]
    # nothing to plot where the contact is off or unloaded (fz = 0 at lift-off and touch-down)
    loaded = solution.active[contact] & (solution.wrenches[contact][:, 2] > 0)
    w = np.where(loaded[:, None], solution.wrenches[contact], np.nan)
    fx, fy, fz, tx, ty, tz = w.T
    tz_min = -mu * (X + Y) * fz + np.abs(Y * fx - mu * tx) + np.abs(X * fy - mu * ty)
    tz_max = mu * (X + Y) * fz - np.abs(Y * fx + mu * tx) - np.abs(X * fy + mu * ty)
    safe = np.sign(-fx * tx) * np.minimum(Y * np.abs(fx), mu * np.abs(tx)) + np.sign(-fy * ty) * np.minimum(
        X * np.abs(fy), mu * np.abs(ty)
    )
    cop_x, cop_y = -ty / fz / X, tx / fz / Y
    yaw = mu * (X + Y) * fz
    margins = [1 - np.abs(fx) / (mu * fz), 1 - np.abs(fy) / (mu * fz), 1 - np.abs(cop_x)]
    margins += [1 - np.abs(cop_y), (tz - tz_min) / yaw, (tz_max - tz) / yaw]
    return {
        "fx/(mu fz)": fx / (mu * fz),
        "fy/(mu fz)": fy / (mu * fz),
        "cop_x/X": cop_x,
        "cop_y/Y": cop_y,
        "tz": tz,
        "tz_safe": safe,
        "margin": np.min(margins, axis=0),
    }


def lines_by_gid(fig) -> dict[str, np.ndarray]:
    return {
        line.get_gid(): np.asarray(line.get_ydata(), dtype=float)
        for ax in fig.axes
        for line in ax.get_lines()
        if line.get_gid()
    }


def test_cwc_plot_shows_the_normalized_components(solution):
    fig = plots.plot_cwc(solution)
    assert len(fig.axes) == 4 * len(solution.contacts)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels.count("friction use") == labels.count("CoP / half size") == 2
    assert labels.count("smallest margin") == 2 and labels.count(r"$\tau_z$ (N m)") == 2
    assert [ax.get_title() for ax in fig.axes if ax.get_title()] == solution.contacts
    lines = lines_by_gid(fig)
    for contact in solution.contacts:
        for key, expected in expected_cwc_lines(solution, contact).items():
            np.testing.assert_allclose(lines[f"{contact}:{key}"], expected, rtol=1e-9, atol=1e-12)
        assert f"{contact}:true_margin" in lines
    assert np.isnan(lines["right_foot:fx/(mu fz)"][SWING]).all()
    assert not np.isnan(lines["left_foot:fx/(mu fz)"]).any()
    right_margin_axes = fig.axes[7]
    spans = [(p.get_x(), p.get_x() + p.get_width()) for p in right_margin_axes.patches]
    t = solution.t
    assert spans == [pytest.approx((t[PHASE_KNOTS[1]], t[PHASE_KNOTS[2]]))]


def test_torque_plot_against_limits(solution, robot):
    fig = plots.plot_torques(solution, robot)
    lines = lines_by_gid(fig)
    ratio = solution.tau / robot.tau_max
    for j, name in enumerate(robot.joint_names):
        np.testing.assert_allclose(lines[f"tau:{name}"], ratio[:, j])
    bars = fig.axes[1].patches
    np.testing.assert_allclose([b.get_height() for b in bars], np.abs(ratio).max(axis=0))
    assert fig.axes[0].get_ylabel() == r"$\tau / \tau_{max}$"
    centroidal = Solution(**{**solution.__dict__, "tau": None})
    with pytest.raises(ValueError, match="no joint torques"):
        plots.plot_torques(centroidal, robot)


def test_centroidal_plot_matches_pinocchio(solution, robot):
    lines = lines_by_gid(plots.plot_centroidal(solution, robot))
    model, data = robot.model, robot.model.createData()
    for k in (0, 7, 20):
        q, v = solution.q[k], solution.v[k]
        com = pin.centerOfMass(model, data, q)
        linear = robot.mass * pin.jacobianCenterOfMass(model, data, q) @ v
        angular = (pin.ccrba(model, data, q, v) @ v)[3:]
        for i, axis in enumerate("xyz"):
            assert lines[f"com:{axis}"][k] == pytest.approx(com[i], abs=1e-12)
            assert lines[f"linear:{axis}"][k] == pytest.approx(linear[i], abs=1e-9)
            assert lines[f"angular:{axis}"][k] == pytest.approx(angular[i], abs=1e-9)
    assert np.ptp(lines["angular:z"]) > 0.1, "the torso yaw should show in the angular momentum"


def test_time_scaling_plot():
    table = [
        {"factor": 1.0, "planning_violation": 0.0, "true_violation": -0.3},
        {"factor": 1.1, "planning_violation": 0.2, "true_violation": -0.1},
        {"factor": 1.2, "planning_violation": 0.5, "true_violation": 0.1},
    ]
    fig = plots.plot_time_scaling(table)
    (ax,) = fig.axes
    lines = {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}
    np.testing.assert_allclose(lines["planning_violation"].get_xdata(), [1.0, 1.1, 1.2])
    np.testing.assert_allclose(lines["true_violation"].get_ydata(), [-0.3, -0.1, 0.1])
    assert ax.get_ylabel() == "worst violation"


def test_save_plots_writes_png_and_pdf(solution, robot, tmp_path):
    table = [{"factor": 1.0, "planning_violation": 0.0, "true_violation": 0.0}]
    files = plots.save_plots(solution, tmp_path / "plots", robot, time_scaling=table)
    names = sorted(p.name for p in files)
    assert names == sorted(
        f"{n}.{e}"
        for n in ("cwc", "centroidal", "stability", "torques", "time_scaling")
        for e in ("png", "pdf")
    )
    for path in files:
        head = path.read_bytes()[:8]
        assert head.startswith(b"\x89PNG" if path.suffix == ".png" else b"%PDF")
        assert path.stat().st_mode & 0o044, "plots should be readable like any new file"
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == names, "temporary files left"


# ------------------------------------------------------------------ whole-stance stability
def sole_placements(robot: robots.Robot, solution: Solution, stance) -> list[pin.SE3]:
    """World placements of a stance's soles: its footholds, or pinocchio's at its first point."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, solution.q[stance.points[0]])
    return [
        solution.foothold_placement(key)
        if key in solution.footholds
        else data.oMf[robot.model.getFrameId(robot.contacts[key].frame)]
        for key in stance.keys
    ]


def support_polygon(robot: robots.Robot, contacts, placements) -> np.ndarray:
    """Convex hull (x, y) of the sole corners: the static region of coplanar flat feet."""
    from scipy.spatial import ConvexHull

    corners = [
        M.act(np.array([sx * robot.contacts[c].half_length, sy * robot.contacts[c].half_width, 0.0]))[:2]
        for c, M in zip(contacts, placements, strict=True)
        for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))
    ]
    hull = ConvexHull(np.array(corners))
    return hull.points[hull.vertices]


def polygon_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance (m) of a vertex of either convex polygon to the other polygon's edges."""

    def to_edges(points, polygon):
        start, end = polygon, np.roll(polygon, -1, axis=0)
        edge = end - start
        s = np.clip(np.einsum("pkj,kj->pk", points[:, None] - start, edge) / (edge**2).sum(axis=1), 0, 1)
        return np.linalg.norm(points[:, None] - (start + s[..., None] * edge), axis=-1).min(axis=1).max()

    return max(to_edges(a, b), to_edges(b, a))


@pytest.fixture(scope="module")
def stability(robot, solution):
    from planner.stance_report import stance_stability

    return stance_stability(solution, robot)


def test_stances_partition_the_loaded_points(solution, stability):
    loaded = np.array([solution.loaded(c) for c in solution.contacts])
    covered = np.concatenate([s.points for s in stability.stances])
    assert sorted(covered) == list(np.flatnonzero(loaded.any(axis=0)))
    for stance in stability.stances:
        for k in stance.points:
            assert {c for c in solution.contacts if solution.loaded(c)[k]} == set(stance.contacts)
    assert [s.contacts for s in stability.stances] == [
        ("left_foot", "right_foot"),
        ("left_foot",),
        ("left_foot", "right_foot"),
    ]


def test_static_regions_are_drawn_while_their_stance_lasts(robot, solution, stability, commands, clips):
    """Flat coplanar feet: each stance's outline is its support polygon, shown during the stance."""
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    t = solution.t - solution.t[0]
    for i, stance in enumerate(stability.stances):
        path = f"/meshcat/{meshcat_viewer.STABILITY_NODE}/region/{i}"
        array = objects[path]["geometries"][0]["data"]["attributes"]["position"]["array"]
        drawn = np.frombuffer(array.data, np.float32).reshape(-1, 3)  # meshcat's Float32Array
        placements = sole_placements(robot, solution, stance)
        assert polygon_gap(drawn[:, :2], support_polygon(robot, stance.contacts, placements)) < 1e-7
        height = max(M.translation[2] for M in placements) + 3e-3
        np.testing.assert_allclose(drawn[:, 2], height, atol=1e-7)
        shown = [track_value(clips[path][".visible"], time) for time in t]
        assert shown == [k in stance.points for k in range(len(t))]


def test_giwc_margin_shell_and_bar_follow_the_margin(robot, solution, stability, clips):
    base = f"/meshcat/{meshcat_viewer.STABILITY_NODE}/margin"
    t = solution.t - solution.t[0]
    margin = np.full(len(t), np.nan)
    for stance in stability.stances:
        margin[stance.points] = stance.margin / (robot.mass * 9.81)
    levels = meshcat_viewer.margin_level(margin, meshcat_viewer.GIWC_MARGIN_COLOURS)
    for i in range(len(meshcat_viewer.GIWC_MARGIN_COLOURS)):
        shown = [track_value(clips[f"{base}/level{i}"][".visible"], time) for time in t]
        assert shown == list(~np.isnan(margin) & (levels == i))
    assert len(set(levels[~np.isnan(margin)])) > 1, "the synthetic motion should use several colours"
    bar = [track_value(clips[f"{base}/bar"][".scale"], time)[2] for time in t]
    expected = np.clip(np.nan_to_num(margin) * meshcat_viewer.GIWC_BAR_LENGTH, 1e-4, None)
    np.testing.assert_allclose(bar, expected)
    com = geometry.com_positions(robot.model, solution.q)
    np.testing.assert_allclose([track_value(clips[base][".position"], time) for time in t], com, atol=1e-12)


def test_stability_plot_shows_margins_regions_and_the_com(robot, solution, stability):
    fig = plots.plot_stability(solution, robot)
    lines = lines_by_gid(fig)
    for i, stance in enumerate(stability.stances):
        np.testing.assert_allclose(lines[f"giwc_margin:{i}"], stance.margin / (robot.mass * 9.81))
        line = next(x for ax in fig.axes for x in ax.lines if x.get_gid() == f"static_region:{i}")
        outline = np.asarray(line.get_xydata())[:-1]
        placements = sole_placements(robot, solution, stance)
        assert polygon_gap(outline, support_polygon(robot, stance.contacts, placements)) < 1e-9
    com = next(x for ax in fig.axes for x in ax.lines if x.get_gid() == "com").get_xydata()
    np.testing.assert_allclose(com, geometry.com_positions(robot.model, solution.q)[:, :2])


# ------------------------------------------------------------------ preview, server
def test_preview_shows_keyframes_and_plays_the_guess(robot, solution):
    postures = [(0.0, robot.q0), (1.0, solution.q[10]), (2.0, solution.q[20])]
    vis = viz.draw_preview(viz.recording_visualizer(), robot, postures, solution.t, solution.q)
    commands = scene_commands(vis.static_html())
    ghosts = {c["path"].split("/")[3] for c in commands if c["path"].startswith("/meshcat/keyframes/")}
    assert ghosts == {"0", "1", "2"}
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    paths = {a["path"] for a in animation["animations"]}
    assert any(p.startswith("/meshcat/robot/visuals/") for p in paths)
    assert "/meshcat/overlays/com" in paths
    assert not any("foot" in p for p in paths), "a preview has no contact wrenches"


def test_a_redrawn_scene_sends_no_mesh_and_shows_what_a_fresh_drawing_shows(robot, solution):
    """:class:`Scene` drawing a second motion: no ``set_object`` under the robot or the keyframe
    ghosts (their meshes went with the first), and the scene then holds what a fresh drawing of
    the second motion holds: the same nodes, transforms and animation."""
    vis = viz.recording_visualizer()
    sent: list[dict] = []
    record = vis.window.send

    def send(command) -> None:
        sent.append(command.lower())
        record(command)

    vis.window.send = send
    scene = meshcat_viewer.Scene(vis, robot)
    scene.solution(solution)
    other = synthetic_solution(robot, KNOTS, 1.5 * DURATION, PHASE_KNOTS)
    meshes = ("/meshcat/robot/", "/meshcat/keyframes/")

    def mesh_objects() -> list[dict]:
        return [c for c in sent if c["type"] == "set_object" and c["path"].startswith(meshes)]

    shapes = len(robot.visual_model.geometryObjects) + len(robot.collision_model.geometryObjects)
    assert len(mesh_objects()) == shapes  # one keyframe ghost
    sent.clear()
    scene.solution(other)
    assert mesh_objects() == []
    redrawn = scene_commands(vis.static_html())
    fresh = scene_commands(viz.static_html(other, robot))

    def content(commands: list[dict]) -> tuple[set, list, list]:
        moves = sorted((c["path"], c["matrix"]) for c in commands if c["type"] == "set_transform")
        animation = [c for c in commands if c["type"] == "set_animation"]
        return {(c["type"], c["path"]) for c in commands}, moves, animation

    assert content(redrawn) == content(fresh)


def test_the_wire_packs_every_command_of_a_scene_as_umsgpack_does(robot, solution):
    """:func:`planner.viz.wire.packb` of each command of a drawn scene (meshes, overlays, the
    animation with its keys packed at once) is ``umsgpack.packb``'s bytes."""
    vis = viz.recording_visualizer()
    sent: list = []
    vis.window.send = sent.append
    viz.draw_solution(vis, solution, robot)
    kinds = {command.lower()["type"] for command in sent}
    assert {"set_object", "set_transform", "set_property", "set_animation", "delete"} <= kinds
    for command in sent:
        data = command.lower()
        assert wire.packb(data) == umsgpack.packb(data), data["type"]
    odd = {"n": [0, 1, -1, 127, 128, -33, 2**16, 2**40], "s": "é" * 40, "x": [1.5] * 20, "b": b"\x00" * 300}
    assert wire.packb(odd) == umsgpack.packb(odd)


def test_live_server_listens_on_loopback_and_avoids_busy_ports(robot, solution):
    first = viz.start_server()
    try:
        second = viz.draw_solution(viz.start_server(), solution, robot)
        try:
            urls = first.url(), second.url()
            assert all(u.startswith("http://127.0.0.1:") for u in urls)
            assert urls[0] != urls[1], "the second server must take another port"
            with urllib.request.urlopen(urls[1], timeout=10) as page:
                assert b"meshcat" in page.read().lower()
            # the server's own copy of the scene is the page write_html writes
            served = scene_commands(second.static_html())
            recorded = scene_commands(viz.static_html(solution, robot))
            assert sorted(c["path"] for c in served) == sorted(c["path"] for c in recorded)
            assert served[-1]["type"] == "set_animation" and served[-1] == recorded[-1]
        finally:
            second.window.server_proc.kill()
    finally:
        first.window.server_proc.kill()


@pytest.mark.parametrize(
    ("script", "reason"),
    [
        ("echo 'error=OSError: no free port'; exit 1", "OSError: no free port"),
        ("exit 3", "it exited with code 3"),
        ("echo zmq_url=tcp://127.0.0.1:6000; exec sleep 60", "it printed no URL within 2 s"),
    ],
)
def test_a_server_that_cannot_start_is_reported_clearly(script, reason, monkeypatch, tmp_path):
    """A stand-in server process (the interpreter replaced by a shell script) that
    reports an error, dies, or hangs half-way; none is left running."""
    fake, pid_file = tmp_path / "python", tmp_path / "pid"
    fake.write_text(f"#!/bin/sh\necho $$ > {pid_file}\n{script}\n")
    fake.chmod(0o755)
    monkeypatch.setattr(server.sys, "executable", str(fake))
    monkeypatch.setattr(server, "START_TIMEOUT_S", 2.0)
    with pytest.raises(ViewerError, match="could not start a meshcat server on 127.0.0.1") as error:
        viz.start_server()
    assert error.value.name == "server" and error.value.value == reason
    assert not Path(f"/proc/{pid_file.read_text().strip()}").exists(), "the server process was left"


# --------------------------------------------------------------------------- CLI
@pytest.fixture(scope="module")
def result_file(solution, tmp_path_factory) -> Path:
    return solution.save(tmp_path_factory.mktemp("result") / "sway.npz")


def test_cli_plot_and_html(result_file, tmp_path, capsys):
    assert main(["plot", str(result_file)]) == 0  # default: next to the result
    assert (result_file.parent / "sway_plots" / "cwc.pdf").is_file()
    assert main(["view", str(result_file), "--html", str(tmp_path / "view.html")]) == 0
    assert "new MeshCat.Viewer" in (tmp_path / "view.html").read_text()
    out = capsys.readouterr().out
    assert "sway_plots/cwc.png" in out and "view.html" in out and "sway_plots/stability.png" in out


def test_cli_verify_prints_one_stability_line_per_stance(robot, solution, stability, tmp_path, capsys):
    import dataclasses

    # planner verify needs a foothold for every stance: the right sole's first, where it stands
    (sole,) = geometry.frame_placements(robot.model, solution.q[:1], robot.contacts["right_foot"].frame)
    yaw = float(np.arctan2(sole[1, 0], sole[0, 0]))
    footholds = {**solution.footholds, "right_foot@0": [*sole[:2, 3], yaw]}
    path = dataclasses.replace(solution, footholds=footholds).save(tmp_path / "sway.npz")
    main(["verify", str(path)])  # the synthetic motion does not verify: the lines are printed anyway
    out = capsys.readouterr().out.splitlines()
    start = next(i for i, line in enumerate(out) if line.startswith("whole-stance stability"))
    lines = out[start + 1 : start + 1 + len(stability.stances)]
    for line, stance in zip(lines, stability.stances, strict=True):
        margin, when = stance.smallest_margin
        assert "+".join(stance.contacts) in line and f"GIWC {stance.face_count:4d} faces" in line
        assert f"{margin / stance.weight:+.4f} m g" in line and f"at {when:.3f} s" in line
        assert f"static region {len(stance.region)} vertices" in line


@pytest.mark.parametrize("command", ["view", "plot"])
def test_cli_rejects_bad_result_files(command, result_file, tmp_path, capsys):
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(result_file.read_bytes()[:500])
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    cases = {
        tmp_path / "missing.npz": "no solution file",
        truncated: "is not a cwc-planner result: not a readable zip",
        other: "is not a cwc-planner result: no 'meta' entry",
    }
    for path, message in cases.items():
        assert (
            main([command, str(path), "--html" if command == "view" else "--out", str(tmp_path / "x")]) == 2
        )
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err


# ----------------------------------------------------------------- with the solver
@pytest.mark.slow
def test_a_solved_step_is_shown_and_plotted(robot):
    """End to end on the real optimizer (talos_step, coarse grid)."""
    solution = planner.solve(problems.build("talos_step", knots=4), verbose=False)
    assert solution.success
    commands = scene_commands(viz.static_html(solution, robot))
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in animation["animations"]}
    assert len([p for p in clips if p.startswith("/meshcat/robot/")]) == len(
        robot.visual_model.geometryObjects
    ), "a stepping robot moves every link"
    for contact in solution.contacts:
        (visible,) = [
            tr for tr in clips[f"/meshcat/overlays/{contact}/force"]["tracks"] if tr["name"] == ".visible"
        ]
        # the arrow shows while the contact is active and loaded (feet lift off and touch
        # down unloaded: zero wrench at those boundary knots)
        loaded = solution.active[contact] & (solution.wrenches[contact][:, 2] > 0)
        assert loaded.sum() == solution.active[contact].sum() - (2 if contact == "right_foot" else 0)
        assert [k["value"] for k in visible["keys"]] == list(loaded)
        cone = wrench_metrics.solution_cone(solution, contact)
        margins = wrench_metrics.smallest_margin(cone, solution.wrenches[contact][loaded])
        assert (meshcat_viewer.margin_level(margins) > 0).all(), "a feasible wrench shown as violating"
    lines = lines_by_gid(plots.plot_cwc(solution))
    for key, expected in expected_cwc_lines(solution, "right_foot").items():
        np.testing.assert_allclose(lines[f"right_foot:{key}"], expected, rtol=1e-9, atol=1e-9)
