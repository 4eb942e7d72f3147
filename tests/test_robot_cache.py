"""Robot cache: a robot read from its entry is the robot built from the URDF; an entry is
data (no pickle), used only from a directory and a file the user owns and nobody else can
write, and only when it records the same robot and key; anything else is rebuilt."""

from __future__ import annotations

import io
import json
import os
import pickle
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robots
from planner import cache as cache_module
from robots import cache as robot_cache
from robots import catalogue, sources


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty cache directory, and no robot in the process-wide memo."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(robot_cache, "_warned", set())
    sources.clear_memo()
    yield tmp_path / "cwc-planner" / "robots"
    sources.clear_memo()


@pytest.fixture
def builds(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The names of the robots built (not read from the cache) from now on."""
    built: list[str] = []
    real = sources.build

    def counting(spec, source):
        built.append(spec.name)
        return real(spec, source)

    monkeypatch.setattr(sources, "build", counting)
    return built


def reload(name: str) -> robots.Robot:
    sources.clear_memo()
    return robots.load(name)


def assert_same_robot(a: robots.Robot, b: robots.Robot) -> None:
    ma, mb = a.model, b.model
    assert (ma.nq, ma.nv, ma.njoints, ma.nframes) == (mb.nq, mb.nv, mb.njoints, mb.nframes)
    assert list(ma.names) == list(mb.names)
    for fa, fb in zip(ma.frames, mb.frames, strict=True):
        assert (fa.name, fa.parentJoint, fa.type) == (fb.name, fb.parentJoint, fb.type)
        np.testing.assert_array_equal(fa.placement.homogeneous, fb.placement.homogeneous)
    for ia, ib in zip(ma.inertias, mb.inertias, strict=True):
        assert ia.mass == ib.mass
        np.testing.assert_array_equal(ia.lever, ib.lever)
        np.testing.assert_array_equal(ia.inertia, ib.inertia)
    for pa, pb in zip(ma.jointPlacements, mb.jointPlacements, strict=True):
        np.testing.assert_array_equal(pa.homogeneous, pb.homogeneous)
    for limit in ("lowerPositionLimit", "upperPositionLimit", "velocityLimit", "effortLimit"):
        np.testing.assert_array_equal(getattr(ma, limit), getattr(mb, limit))
    np.testing.assert_array_equal(a.q0, b.q0)
    assert a.contacts == b.contacts
    assert (a.locked, a.renamed_frames, a.source) == (b.locked, b.renamed_frames, b.source)
    assert a.package_dirs == b.package_dirs
    # same kinematics: the soles of q0 where pinocchio puts them in both models
    da, db = ma.createData(), mb.createData()
    pin.framesForwardKinematics(ma, da, a.q0)
    pin.framesForwardKinematics(mb, db, b.q0)
    for foot in robots.FOOT_NAMES:
        np.testing.assert_array_equal(
            da.oMf[ma.getFrameId(foot)].homogeneous, db.oMf[mb.getFrameId(foot)].homogeneous
        )


def entry_of(cache: Path, name: str) -> Path:
    (entry,) = cache.glob(f"{name}-*.npz")
    return entry


@pytest.mark.parametrize("name", robots.available())
def test_cached_robot_is_the_built_robot(cache: Path, name: str, builds: list[str]) -> None:
    built = robots.load(name)  # empty cache: built, then written
    entry = entry_of(cache, name)
    assert entry.stat().st_mode & 0o777 == 0o600
    cached = reload(name)
    assert builds == [name]  # the second load read the entry
    assert cached is not built
    assert_same_robot(cached, built)
    assert cached.model == built.model  # pinocchio's own comparison


def test_a_file_robot_is_cached_under_its_files(cache: Path, builds: list[str]) -> None:
    human = str(robots.share_dir() / "example-robot-data/robots/human_description/robots/human.urdf")
    built = robots.load(human)
    assert_same_robot(reload(human), built)
    assert len(builds) == 1


def test_the_entry_is_data_not_code(cache: Path) -> None:
    """np.load without pickle reads every member; the record says what the entry is."""
    robots.load("romeo")
    with np.load(entry_of(cache, "romeo"), allow_pickle=False) as archive:
        assert set(archive.files) == {"record", "model", "q0"}
        record = json.loads(bytes(archive["record"]).decode())
    assert record["name"] == "romeo"
    assert record["key"] == robot_cache.cache_key(catalogue.spec("romeo"))


def test_corrupt_entry_is_rebuilt(cache: Path, builds: list[str]) -> None:
    reference = robots.load("talos")
    entry = entry_of(cache, "talos")
    good = entry.read_bytes()
    buffer = io.BytesIO()
    np.savez(buffer, record=np.frombuffer(b'{"format": 1}', np.uint8))
    malformed = [b"", b"not an archive", good[:1000], pickle.dumps({"foreign": 1}), buffer.getvalue()]
    for garbage in malformed:
        entry.write_bytes(garbage)
        assert_same_robot(reload("talos"), reference)
        assert entry.read_bytes() != garbage  # rewritten whole
        assert_same_robot(reload("talos"), reference)  # and read back
    assert len(builds) == 1 + len(malformed)


def test_a_pickle_in_the_cache_is_never_unpickled(cache: Path, tmp_path: Path) -> None:
    """A planted pickle whose loading would run code (create a file) is not loaded."""
    robots.load("romeo")
    marker = tmp_path / "ran"

    class Payload:
        def __reduce__(self):
            return (Path.touch, (marker,))

    entry_of(cache, "romeo").write_bytes(pickle.dumps(Payload()))
    assert reload("romeo").name == "romeo"
    assert not marker.exists()


def test_an_entry_under_another_robots_key_is_rebuilt(cache: Path, builds: list[str]) -> None:
    """romeo's entry copied to talos's key: talos is rebuilt (its record names romeo), not romeo's
    model labelled talos."""
    talos = robots.load("talos")
    romeo = robots.load("romeo")
    entry_of(cache, "talos").write_bytes(entry_of(cache, "romeo").read_bytes())
    loaded = reload("talos")
    assert loaded.nq == talos.nq != romeo.nq
    assert loaded.mass == pytest.approx(talos.mass)
    assert builds == ["talos", "romeo", "talos"]


@pytest.mark.parametrize("mode", [0o775, 0o777, 0o757])
def test_a_directory_others_can_write_is_not_used(cache: Path, builds: list[str], mode: int) -> None:
    robots.load("romeo")
    cache.chmod(mode)
    with pytest.warns(robots.RobotCacheWarning, match=r"robot cache not used: .*robots is writable by"):
        reload("romeo")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # one message per process
        reload("romeo")
    assert builds == ["romeo"] * 3  # the valid entry was not read
    cache.chmod(0o700)
    reload("romeo")
    assert builds == ["romeo"] * 3


def test_a_parent_directory_others_can_write_is_not_used(cache: Path, builds: list[str]) -> None:
    robots.load("romeo")
    cache.parent.chmod(0o777)
    with pytest.warns(robots.RobotCacheWarning, match="cwc-planner is writable by others"):
        reload("romeo")
    assert builds == ["romeo", "romeo"]


@pytest.mark.parametrize("mode", [0o620, 0o602, 0o666])
def test_an_entry_others_can_write_is_not_read(cache: Path, builds: list[str], mode: int) -> None:
    robots.load("romeo")
    entry_of(cache, "romeo").chmod(mode)
    reload("romeo")
    assert builds == ["romeo", "romeo"]
    assert entry_of(cache, "romeo").stat().st_mode & 0o777 == 0o600  # rewritten as the user's own


def test_a_directory_owned_by_someone_else_is_not_used(
    cache: Path, builds: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    robots.load("romeo")
    uid = os.getuid()
    monkeypatch.setattr(cache_module.os, "geteuid", lambda: uid + 1)
    with pytest.warns(robots.RobotCacheWarning, match=rf"belongs to user id {uid}, not to this user"):
        reload("romeo")
    assert builds == ["romeo", "romeo"]


def test_an_entry_owned_by_someone_else_is_not_read(cache: Path, builds: list[str]) -> None:
    robots.load("romeo")
    entry = entry_of(cache, "romeo")
    if os.geteuid() != 0:
        pytest.skip("giving a file to another user needs root")
    os.chown(entry, 12345, -1)
    reload("romeo")
    assert builds == ["romeo", "romeo"]
    assert entry.stat().st_uid == os.getuid()  # replaced by the user's own


def test_a_symlinked_entry_is_not_followed(cache: Path, builds: list[str], tmp_path: Path) -> None:
    robots.load("romeo")
    entry = entry_of(cache, "romeo")
    elsewhere = tmp_path / "elsewhere.npz"
    entry.rename(elsewhere)
    entry.symlink_to(elsewhere)
    reload("romeo")
    assert builds == ["romeo", "romeo"]


def test_entry_is_keyed_by_the_files(cache: Path) -> None:
    """Another URDF (or spec) gives another key: the key hashes what the robot is built from."""
    spec = catalogue.spec("talos")
    key = robot_cache.cache_key(spec)
    other_urdf = catalogue.spec("romeo").urdf
    from dataclasses import replace

    assert robot_cache.cache_key(replace(spec, urdf=other_urdf)) != key
    assert robot_cache.cache_key(replace(spec, srdf=None)) != key
    assert robot_cache.cache_key(replace(spec, mu=0.5)) != key


def test_lazy_geometry_is_pinocchios_reading_of_the_urdf(cache: Path) -> None:
    robot = robots.load("talos")
    assert "visual_model" not in robot.__dict__  # not read by the load
    share = catalogue.share_dir()
    model, collision, visual = pin.buildModelsFromUrdf(
        str(robot.urdf_path), package_dirs=[str(share)], root_joint=pin.JointModelFreeFlyer()
    )
    for lazy, reference in ((robot.visual_model, visual), (robot.collision_model, collision)):
        assert [g.name for g in lazy.geometryObjects] == [g.name for g in reference.geometryObjects]
        for g, h in zip(lazy.geometryObjects, reference.geometryObjects, strict=True):
            assert (g.parentJoint, g.parentFrame) == (h.parentJoint, h.parentFrame)
            np.testing.assert_array_equal(g.placement.homogeneous, h.placement.homogeneous)
            assert model.frames[h.parentFrame].name == robot.model.frames[g.parentFrame].name
