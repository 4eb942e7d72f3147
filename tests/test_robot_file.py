"""Robots from files: a robot file (TOML) and bare URDF paths, their soles measured from the
geometry (the long axis found), their package:// meshes found, and every failure a named
RobotError that says what to change."""

from __future__ import annotations

import re
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robots
from planner import Solution
from planner.errors import ResultFileError, RobotError

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parents[1]
SHARE = robots.share_dir()
HUMAN = SHARE / "example-robot-data" / "robots" / "human_description" / "robots" / "human.urdf"
ICUB = SHARE / "example-robot-data" / "robots" / "icub_description" / "robots" / "icub_reduced.urdf"


@pytest.fixture(autouse=True)
def cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """A cache of this module's own (robots built here are not left in the user's)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.getbasetemp() / "cache"))


def biped(
    tmp_path: Path,
    foot: str = '<box size="0.2 0.08 0.02"/>',
    foot_rpy: str = "0 0 0",
    names: tuple[str, str] = ("left_foot", "right_foot"),
    right_leg: float = 0.5,
) -> Path:
    """A small biped URDF: a 10 kg box body, hips (revolute about y) 0.1 m to each side and
    0.2 m below it, legs of 0.5 m (the right one ``right_leg``) to a foot link whose collision
    geometry is ``foot`` (turned by ``foot_rpy``) with its centre 0.01 m below the ankle."""
    inertial = (
        '<inertial><mass value="{m}"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    legs = ""
    for side, y, name, leg in (("left", 0.1, names[0], 0.5), ("right", -0.1, names[1], right_leg)):
        legs += f"""
  <joint name="{side}_hip" type="revolute"><parent link="body"/><child link="{side}_leg"/>
    <origin xyz="0 {y} -0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="100" velocity="5"/></joint>
  <link name="{side}_leg">{inertial.format(m=1)}</link>
  <joint name="{side}_ankle" type="revolute"><parent link="{side}_leg"/><child link="{name}"/>
    <origin xyz="0 0 -{leg}"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="5"/></joint>
  <link name="{name}">{inertial.format(m=0.5)}
    <collision><origin xyz="0.03 0 -0.01" rpy="{foot_rpy}"/><geometry>{foot}</geometry></collision></link>"""
    urdf = tmp_path / "biped.urdf"
    urdf.write_text(f'<robot name="biped"><link name="body">{inertial.format(m=10)}</link>{legs}</robot>')
    return urdf


def robot_file(tmp_path: Path, text: str, name: str = "robot.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def lowest_vertices(robot: robots.Robot, foot: str, kind: pin.GeometryType) -> np.ndarray:
    """World points (N, 3) of the foot's meshes at q0, by pinocchio's own geometry placement."""
    geometry = robot.visual_model if kind == pin.GeometryType.VISUAL else robot.collision_model
    data, gdata = robot.model.createData(), geometry.createData()
    pin.forwardKinematics(robot.model, data, robot.q0)
    pin.updateGeometryPlacements(robot.model, data, geometry, gdata)
    joint = robot.model.frames[robot.frame_id(foot)].parentJoint
    points = [
        np.asarray(g.geometry.vertices()) @ gdata.oMg[i].rotation.T + gdata.oMg[i].translation
        for i, g in enumerate(geometry.geometryObjects)
        if g.parentJoint == joint and hasattr(g.geometry, "vertices")
    ]
    return np.vstack(points)


def test_human_by_path_stands_on_its_soles() -> None:
    """example-robot-data's human (Y-up, links called left_foot/right_foot) loads from its URDF
    path: the soles are flat at z = 0, the foot meshes touch the ground inside the sole
    rectangles, and the rectangles are tight around the meshes' lowest points."""
    human = robots.load(str(HUMAN))
    assert human.name == str(HUMAN.resolve()) and human.feet == ["left_foot", "right_foot"]
    assert human.renamed_frames == {"left_foot": "urdf/left_foot", "right_foot": "urdf/right_foot"}
    assert human.model.frames[human.frame_id("urdf/left_foot")].type == pin.FrameType.BODY
    for foot in human.feet:
        placement = human.placement(foot)
        np.testing.assert_allclose(placement.rotation[:, 2], [0, 0, 1], atol=1e-9)
        assert abs(placement.translation[2]) < 1e-9
        np.testing.assert_allclose(placement.rotation[:, 0], [1, 0, 0], atol=1e-6)  # faces +x
        points = lowest_vertices(human, foot, pin.GeometryType.VISUAL)
        assert points[:, 2].min() == pytest.approx(0.0, abs=1e-6)  # the mesh stands on the ground
        sole = points[points[:, 2] < 3e-3]
        local = (sole - placement.translation) @ placement.rotation
        surface = human.contacts[foot]
        assert np.all(np.abs(local[:, 0]) <= surface.half_length + 1e-9)
        assert np.all(np.abs(local[:, 1]) <= surface.half_width + 1e-9)
        assert np.abs(local[:, 0]).max() == pytest.approx(surface.half_length, abs=1e-6)
        assert np.abs(local[:, 1]).max() == pytest.approx(surface.half_width, abs=1e-6)
    assert 0.1 < human.contacts["left_foot"].half_length < 0.16  # a 20-30 cm foot
    assert human.com()[2] > 0.8  # standing up: the URDF's y axis is up
    assert human.source.urdf == str(HUMAN.resolve())


def test_human_robot_file_in_the_repository() -> None:
    """tests/data/human.toml: the URDF by package://, its friction; the source records the files."""
    robot = robots.load(str(DATA / "human.toml"))
    by_path = robots.load(str(HUMAN))
    assert robot.name == str((DATA / "human.toml").resolve())
    assert robot.contacts["left_foot"].mu == 0.7
    assert robot.contacts["left_foot"].half_length == by_path.contacts["left_foot"].half_length
    np.testing.assert_allclose(robot.q0, by_path.q0)
    source = robot.source
    assert source.robot_file == robot.name and source.urdf == str(HUMAN.resolve())
    import hashlib

    assert source.urdf_sha256 == hashlib.sha256(HUMAN.read_bytes()).hexdigest()
    assert source.robot_file_sha256 == hashlib.sha256((DATA / "human.toml").read_bytes()).hexdigest()


def test_the_example_of_docs_robots_md_loads(tmp_path: Path) -> None:
    """The complete robot file of docs/robots.md (iCub, whose sole meshes are turned by 90°:
    the file gives the sole's size) loads; its soles are the given size, along the direction the
    robot faces."""
    text = (ROOT / "docs" / "robots.md").read_text()
    example = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    robot = robots.load(str(robot_file(tmp_path, example, "icub.toml")))
    left = robot.contacts["left_foot"]
    assert (2 * left.half_length, 2 * left.half_width) == pytest.approx((0.156, 0.061))
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.q0)
    left, right = (data.oMi[robot.model.getJointId(f"{s}_hip_pitch")].translation for s in "lr")
    facing = np.cross(left - right, [0, 0, 1])
    for foot in robot.feet:  # (the IK that flattens the soles moves the hips by microns)
        np.testing.assert_allclose(
            robot.placement(foot).rotation[:, 0], facing / np.linalg.norm(facing), atol=1e-5
        )


def test_icub_sole_long_axis_across_is_a_named_error() -> None:
    """iCub's sole meshes come out turned by 90° (long across the direction it faces): the bare
    URDF is refused with an error that names the foot and the robot file table that fixes it."""
    with pytest.raises(RobotError, match=r"sole of foot 'l_sole' \(15\.6 x 6\.1 cm\).*\[sole\]") as error:
        robots.load(str(ICUB))
    assert error.value.name == "sole"


def test_box_feet_long_axis_is_found(tmp_path: Path) -> None:
    """A box foot turned by 20° about its link's z: the contact frame's x axis is the box's long
    axis (not the link's x), and the sole is the box's bottom face."""
    yaw = np.radians(20.0)
    robot = robots.load(str(biped(tmp_path, foot_rpy=f"0 0 {yaw}")))
    box = pin.rpy.rpyToMatrix(0, 0, yaw)
    for foot in robot.feet:
        surface = robot.contacts[foot]
        assert (surface.half_length, surface.half_width) == pytest.approx((0.1, 0.04), abs=1e-9)
        link = robot.placement(f"urdf/{foot}")
        placement = robot.placement(foot)
        np.testing.assert_allclose(placement.rotation[:, 0], link.rotation @ box[:, 0], atol=1e-9)
        # the bottom face's centre: the box centre 0.01 m below the ankle, 0.01 m lower still
        np.testing.assert_allclose(placement.translation, link.act(np.array([0.03, 0.0, -0.02])), atol=1e-9)
    assert robot.leg_length == pytest.approx(0.5 + 0.02, abs=1e-9)  # hip to sole, closed form


def test_helpers_are_pinocchios_numbers(tmp_path: Path) -> None:
    robot = robots.load(str(biped(tmp_path)))
    q = robot.q0.copy()
    q[robot.joint_index("left_hip")] = 0.3
    data = robot.model.createData()
    for config in (None, q):
        at = robot.q0 if config is None else config
        np.testing.assert_allclose(robot.com(config), pin.centerOfMass(robot.model, data, at), atol=1e-12)
        pin.framesForwardKinematics(robot.model, data, at)
        for frame in ("left_foot", "urdf/right_foot", "body"):
            np.testing.assert_allclose(
                robot.placement(frame, config).homogeneous,
                data.oMf[robot.model.getFrameId(frame)].homogeneous,
            )
    stance = robot.stance()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    left, right = (data.oMf[robot.model.getFrameId(f)].translation for f in robot.feet)
    assert stance.width == pytest.approx(np.linalg.norm(left[:2] - right[:2]))
    np.testing.assert_allclose(stance.midpoint, (left[:2] + right[:2]) / 2)
    assert stance.footholds["left_foot"][2] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(RobotError, match="q must be"):
        robot.com(np.zeros(3))


# ------------------------------------------------------------------ failures, named
def test_a_bare_urdf_whose_feet_have_no_telling_names(tmp_path: Path) -> None:
    with pytest.raises(
        RobotError, match=r"cannot tell the feet.*write a robot file.*feet = \[left, right\]"
    ) as error:
        robots.load(str(biped(tmp_path, names=("paw_a", "paw_b"))))
    assert error.value.name == "feet"


def test_a_missing_link_is_named(tmp_path: Path) -> None:
    urdf = biped(tmp_path)
    path = robot_file(tmp_path, f'urdf = "{urdf.name}"\nfeet = ["left_toe", "right_foot"]\n')
    with pytest.raises(
        RobotError, match=r"no link or frame 'left_toe' \(robot file key `feet`\).*left_foot"
    ) as e:
        robots.load(str(path))
    assert e.value.name == "feet"


def test_a_foot_with_no_flat_sole(tmp_path: Path) -> None:
    with pytest.raises(RobotError, match=r"foot 'left_foot' has no flat sole.*`feet`.*\[sole\]") as error:
        robots.load(str(biped(tmp_path, foot='<sphere radius="0.05"/>')))
    assert error.value.name == "feet"


def test_a_posture_the_ik_cannot_flatten(tmp_path: Path) -> None:
    """Legs of 0.5 and 0.4 m, all joints locked but the left ankle (a pitch): the soles are 10 cm
    apart in height and nothing can roll a foot, so they cannot both be put flat."""
    urdf = biped(tmp_path, right_leg=0.4)
    path = robot_file(
        tmp_path, f'urdf = "{urdf.name}"\nfeet = ["left_foot", "right_foot"]\nkept_joints = "left_ankle"\n'
    )
    with pytest.raises(
        RobotError, match=r"cannot both be put flat.*`reference`.*`posture`.*`kept_joints`"
    ) as e:
        robots.load(str(path))
    assert e.value.name == "posture"
    heights = re.search(r"left_foot at ([-+.\d]+) cm, right_foot at ([-+.\d]+) cm", str(e.value))
    assert float(heights[2]) - float(heights[1]) == pytest.approx(10.0)  # the soles' heights, 10 cm apart


def test_meshes_in_the_urdfs_own_package_folder(tmp_path: Path) -> None:
    """A URDF inside its package folder finds its package:// meshes without any setting."""
    package = tmp_path / "my_human" / "robots"
    package.mkdir(parents=True)
    shutil.copytree(HUMAN.parents[1] / "meshes", tmp_path / "my_human" / "meshes")
    text = HUMAN.read_text().replace(
        "package://example-robot-data/robots/human_description/", "package://my_human/"
    )
    (package / "human.urdf").write_text(text)
    robot = robots.load(str(package / "human.urdf"))
    assert robot.package_dirs == (tmp_path,)
    assert len(robot.visual_model.geometryObjects) == 23


def test_meshes_not_found_name_the_package_and_the_key(tmp_path: Path) -> None:
    text = HUMAN.read_text().replace(
        "package://example-robot-data/robots/human_description/", "package://elsewhere/"
    )
    (tmp_path / "human.urdf").write_text(text)
    with pytest.raises(
        RobotError, match=r"package 'elsewhere' is in none of the package directories.*`package_dirs`"
    ) as error:
        robots.load(str(tmp_path / "human.urdf"))
    assert (error.value.name, error.value.value) == ("package_dirs", "elsewhere")
    # the key it names fixes it
    (tmp_path / "meshes" / "elsewhere").mkdir(parents=True)
    shutil.copytree(HUMAN.parents[1] / "meshes", tmp_path / "meshes" / "elsewhere" / "meshes")
    path = robot_file(
        tmp_path, 'urdf = "human.urdf"\nfeet = ["left_foot", "right_foot"]\npackage_dirs = ["meshes"]\n'
    )
    assert robots.load(str(path)).package_dirs == ((tmp_path / "meshes").resolve(),)


def test_a_mesh_missing_from_its_package_folder_is_named(tmp_path: Path) -> None:
    """The package's folder is found but the mesh is not in it: the error names the folder, the
    file and the key."""
    package = tmp_path / "my_human"
    (package / "robots").mkdir(parents=True)
    shutil.copytree(HUMAN.parents[1] / "meshes", package / "meshes")
    (package / "meshes" / "foot_mesh.STL").unlink()
    text = HUMAN.read_text().replace(
        "package://example-robot-data/robots/human_description/", "package://my_human/"
    )
    (package / "robots" / "human.urdf").write_text(text)
    with pytest.raises(
        RobotError,
        match=rf"folder of package 'my_human' \({re.escape(str(package))}\) has no meshes/foot_mesh\.STL",
    ) as error:
        robots.load(str(package / "robots" / "human.urdf"))
    assert (error.value.name, error.value.value) == (
        "package_dirs",
        "package://my_human/meshes/foot_mesh.STL",
    )


def test_a_foot_without_geometry_is_named(tmp_path: Path) -> None:
    urdf = biped(tmp_path)
    urdf.write_text(re.sub(r"<collision>.*?</collision>", "", urdf.read_text()))
    with pytest.raises(
        RobotError, match=r"foot 'left_foot' has no collision or visual geometry.*`feet`"
    ) as e:
        robots.load(str(urdf))
    assert (e.value.name, e.value.value) == ("feet", "left_foot")


def test_an_unreadable_urdf_is_named(tmp_path: Path) -> None:
    urdf = biped(tmp_path)
    urdf.write_text(urdf.read_text()[:200])
    with pytest.raises(RobotError, match=r"cannot read the URDF .*biped\.urdf") as error:
        robots.load(str(urdf))
    assert error.value.name == "urdf"


@pytest.mark.parametrize(
    ("hands", "message"),
    [
        ('["left_leg", "right_palm"]', r"no link or frame 'right_palm' \(robot file key `hands`\)"),
        ('["left_leg", "right_leg"]', r"hand 'left_leg' has no collision geometry.*`hands`"),
    ],
)
def test_hand_mistakes_are_named(tmp_path: Path, hands: str, message: str) -> None:
    biped(tmp_path)
    path = robot_file(tmp_path, f'urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\nhands = {hands}\n')
    with pytest.raises(RobotError, match=message) as error:
        robots.load(str(path))
    assert error.value.name == "hands"


@pytest.mark.parametrize(
    ("text", "key", "message"),
    [
        ('feet = ["a", "b"]\n', "urdf", "`urdf` is missing"),
        ('urdf = "biped.urdf"\n', "feet", "`feet` is missing"),
        ('urdf = "biped.urdf"\nfeet = ["left_foot"]\n', "feet", r"must be \[left, right\]"),
        (
            'urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\nfoot = 1\n',
            "foot",
            "not a robot file key",
        ),
        ('urdf = "nowhere.urdf"\nfeet = ["left_foot", "right_foot"]\n', "urdf", "not found"),
        ('urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\nmu = -1\n', "mu", "finite number > 0"),
        (
            'urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\n[sole]\nlength = 0.2\n',
            "sole",
            "length, width",
        ),
        (
            'urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\n[posture]\nknee = 0.2\n',
            "posture.knee",
            "knee",
        ),
        (
            'urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\npackage_dirs = ["no"]\n',
            "package_dirs",
            "not a dir",
        ),
        ("urdf = [\n", "robot", "not valid TOML"),
        ('urdf = "biped.urdf"\nfeet = "left_foot"\n', "feet", r"must be \[left, right\]"),
        ('urdf = 3\nfeet = ["left_foot", "right_foot"]\n', "urdf", "must be a path"),
        (
            'urdf = "biped.urdf"\nsrdf = "none.srdf"\nfeet = ["left_foot", "right_foot"]\n',
            "srdf",
            "not found",
        ),
        (
            'urdf = "package://nowhere_pkg/biped.urdf"\nfeet = ["left_foot", "right_foot"]\n',
            "urdf",
            "package 'nowhere_pkg' is in none",
        ),
        (
            'urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\nhands = ["a"]\n',
            "hands",
            r"\[left, right\]",
        ),
        ('urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\nhand_mu = 0\n', "hand_mu", "> 0"),
        ('urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\nreference = 1\n', "reference", "string"),
        ('urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\nposture = 1\n', "posture", "table"),
        (
            'urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\n[posture]\nleft_hip = true\n',
            "posture.left_hip",
            "finite angle",
        ),
        (
            'urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\n[sole]\nlength = 0.2\nwidth = -1\n',
            "sole.width",
            "> 0",
        ),
        (
            'urdf = "biped.urdf"\nfeet = ["left_foot", "right_foot"]\npackage_dirs = "x"\n',
            "package_dirs",
            "list",
        ),
    ],
)
def test_robot_file_mistakes_are_named(tmp_path: Path, text: str, key: str, message: str) -> None:
    biped(tmp_path)
    with pytest.raises(RobotError, match=message) as error:
        robots.load(str(robot_file(tmp_path, text)))
    assert error.value.name == key


def test_an_unknown_reference_lists_the_srdfs(tmp_path: Path) -> None:
    path = robot_file(tmp_path, f'urdf = "{ICUB}"\nsrdf = "{ICUB.parents[1] / "srdf" / "icub.srdf"}"\n'
                                'reference = "crouching"\nfeet = ["l_sole", "r_sole"]\n')  # fmt: skip
    with pytest.raises(
        RobotError, match=r"no reference configuration 'crouching'.*it has: half_sitting"
    ) as error:
        robots.load(str(path))
    assert error.value.name == "reference"


def test_no_such_robot_or_file() -> None:
    with pytest.raises(RobotError, match=r"unknown robot 'hrp4'; available: talos.*no such file") as error:
        robots.load("hrp4")
    assert error.value.name == "robot"


# ------------------------------------------------------------------ results carry their robot
def still_solution(robot: robots.Robot) -> Solution:
    """Two knots standing still in q0 on both feet, holding the weight (a valid result)."""
    K = 3
    weight = robot.mass * 9.81 / 2
    cones = {c: {"half_length": s.half_length, "half_width": s.half_width, "mu": s.mu, "friction": "pyramid"}
             for c, s in robot.contacts.items()}  # fmt: skip
    return Solution(
        robot=robot.name,
        t=np.linspace(0.0, 1.0, K),
        q=np.tile(robot.q0, (K, 1)),
        v=np.zeros((K, robot.nv)),
        a=np.zeros((K, robot.nv)),
        wrenches={c: np.tile([0, 0, weight, 0, 0, 0], (K, 1)).astype(float) for c in robot.feet},
        active={c: np.ones(K, bool) for c in robot.feet},
        phase_durations=[1.0],
        phase_knots=[0],
        cones={c: cones[c] for c in robot.feet},
        true_cones={c: cones[c] for c in robot.feet},
        robot_source=None if isinstance(robot.source, str) else robot.source.as_dict(),
    )


def test_a_result_records_its_robot_file(tmp_path: Path) -> None:
    urdf = biped(tmp_path)
    path = robot_file(tmp_path, f'urdf = "{urdf.name}"\nfeet = ["left_foot", "right_foot"]\n')
    robot = robots.load(str(path))
    saved = still_solution(robot).save(tmp_path / "result.npz")
    loaded = Solution.load(saved)
    assert loaded.robot == str(path.resolve())
    assert loaded.robot_source == robot.source.as_dict()
    assert robots.load_for(loaded.robot, loaded.robot_source) is robot
    # the URDF changes: the result still loads, with a warning that names the file
    urdf.write_text(urdf.read_text() + "<!-- edited -->\n")
    with pytest.warns(robots.RobotChangedWarning, match=rf"URDF {re.escape(str(urdf))} .* changed since"):
        Solution.load(saved)
    # the robot file is gone: a named error
    path.unlink()
    with pytest.raises(
        ResultFileError, match=r"robot .*robot\.toml this result was planned with is gone"
    ) as error:
        Solution.load(saved)
    assert error.value.name == "robot"


def test_a_result_of_a_bare_urdf(tmp_path: Path) -> None:
    robot = robots.load(str(biped(tmp_path)))
    loaded = Solution.load(still_solution(robot).save(tmp_path / "result.npz"))
    assert loaded.robot == robot.name and loaded.robot_source["urdf_sha256"] == robot.source.urdf_sha256
    assert "robot_file" not in loaded.robot_source


def test_a_malformed_robot_source_is_named(tmp_path: Path) -> None:
    robot = robots.load(str(biped(tmp_path)))
    solution = still_solution(robot)
    solution.robot_source = {"path": 1}
    with pytest.raises(ResultFileError, match="robot_source") as error:
        solution.save(tmp_path / "bad.npz")
    assert error.value.name == "robot_source"
