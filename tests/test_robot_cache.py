"""Robot cache: a robot loaded from its pickle is the robot built from the URDF, a corrupt
entry is rebuilt, and the geometry read lazily is pinocchio's own reading of the URDF."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robots
from robots import catalogue


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty cache directory, and no robot in the process-wide memo."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    catalogue._load.cache_clear()
    yield tmp_path / "cwc-planner" / "robots"
    catalogue._load.cache_clear()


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
    assert a.locked == b.locked
    # same kinematics: the soles of q0 where pinocchio puts them in both models
    da, db = ma.createData(), mb.createData()
    pin.framesForwardKinematics(ma, da, a.q0)
    pin.framesForwardKinematics(mb, db, b.q0)
    for foot in robots.FOOT_NAMES:
        np.testing.assert_array_equal(
            da.oMf[ma.getFrameId(foot)].homogeneous, db.oMf[mb.getFrameId(foot)].homogeneous
        )


@pytest.mark.parametrize("name", robots.available())
def test_cached_robot_is_the_built_robot(cache: Path, name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    built = robots.load(name)  # empty cache: built, then written
    entries = list(cache.glob(f"{name}-*.pickle"))
    assert len(entries) == 1
    catalogue._load.cache_clear()

    def no_build(name: str) -> robots.Robot:
        raise AssertionError("the cache entry was not used")

    monkeypatch.setattr(catalogue, "build", no_build)
    cached = robots.load(name)
    assert cached is not built
    assert_same_robot(cached, built)
    assert cached.model == built.model  # pinocchio's own comparison


def test_corrupt_entry_is_rebuilt(cache: Path) -> None:
    reference = robots.load("talos")
    (entry,) = cache.glob("talos-*.pickle")
    for garbage in (b"", b"not a pickle", entry.read_bytes()[:1000], pickle.dumps({"foreign": 1})):
        entry.write_bytes(garbage)
        catalogue._load.cache_clear()
        assert_same_robot(robots.load("talos"), reference)
        model, q0 = pickle.loads(entry.read_bytes())[:2]  # rewritten whole
        assert model == reference.model
        np.testing.assert_array_equal(q0, reference.q0)


def test_entry_is_keyed_by_the_files(cache: Path) -> None:
    """Another URDF (or spec) gives another entry: the key hashes what the robot is built from."""
    spec = catalogue.SPECS["talos"]
    share = catalogue.share_dir()
    urdf, srdf = catalogue._files(spec, share)
    key = catalogue._cache_key(spec, urdf, srdf)
    other_urdf, _ = catalogue._files(catalogue.SPECS["romeo"], share)
    assert catalogue._cache_key(spec, other_urdf, srdf) != key
    assert catalogue._cache_key(spec, urdf, None) != key
    assert catalogue._cache_key(catalogue.RobotSpec(**{**spec.__dict__, "mu": 0.5}), urdf, srdf) != key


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
