"""``planner simulate --video`` and ``planner view --video``: MuJoCo's offscreen renderer and
ffmpeg, checked by decoding the file (frame count, size, frames that change over time). The
motion is short: the synthetic Talos sway of tests/conftest.py, replayed under the joint PD with
little settling and holding, or drawn as planned."""

from __future__ import annotations

import imageio_ffmpeg
import numpy as np
import pytest
from conftest import synthetic_solution

import robots
from planner import cli
from planner.errors import SimulationError
from planner.sim.simulate import scene, simulate
from planner.sim.video import check_video, frame_steps, parse_size, render_plan, render_video

ROBOT = robots.load("talos")
FPS, WIDTH, HEIGHT = 10.0, 96, 64


@pytest.fixture(scope="module")
def plan():
    return synthetic_solution(ROBOT, 11, 1.0)


@pytest.fixture(scope="module")
def replay(plan):
    sim = scene(plan, ROBOT)
    (result,) = simulate(plan, controller="pd", robot=ROBOT, sim=sim, settle=0.1, hold=0.1)
    return sim, result


def decoded(path) -> tuple[dict, list[np.ndarray]]:
    frames = imageio_ffmpeg.read_frames(str(path))
    meta = next(frames)
    width, height = meta["size"]
    return meta, [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in frames]


def test_an_mp4_has_a_frame_per_step_of_the_rate_and_they_change(replay, tmp_path) -> None:
    sim, result = replay
    path = tmp_path / "sway.mp4"
    count = render_video(sim, result, path, FPS, WIDTH, HEIGHT)
    t = result.recording.t
    assert count == int(np.floor((t[-1] - t[0]) * FPS + 1e-9)) + 1
    meta, frames = decoded(path)
    assert meta["codec"] == "h264" and meta["size"] == (WIDTH, HEIGHT) and meta["fps"] == FPS
    assert len(frames) == count
    assert all(frame.std() > 1.0 for frame in frames)  # not blank
    changes = [np.abs(b.astype(int) - a).mean() for a, b in zip(frames[:-1], frames[1:], strict=False)]
    assert np.abs(frames[-1].astype(int) - frames[0]).mean() > 0.5
    assert sum(c > 0.05 for c in changes) > len(changes) // 3  # the robot moves in most of them
    assert [p.name for p in tmp_path.iterdir()] == ["sway.mp4"]


def test_a_gif(replay, tmp_path) -> None:
    sim, result = replay
    count = render_video(sim, result, tmp_path / "sway.gif", FPS, WIDTH, HEIGHT, planned=False)
    meta, frames = decoded(tmp_path / "sway.gif")
    assert meta["codec"].startswith("gif") and len(frames) == count and meta["size"] == (WIDTH, HEIGHT)


def changes(frames: list[np.ndarray]) -> list[float]:
    return [float(np.abs(b.astype(int) - a).mean()) for a, b in zip(frames[:-1], frames[1:], strict=False)]


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_the_plan_alone_has_a_frame_per_step_of_the_rate_and_it_moves(replay, plan, tmp_path, suffix) -> None:
    sim, _ = replay
    path = tmp_path / f"plan{suffix}"
    count = render_plan(sim, plan, path, FPS, WIDTH, HEIGHT)
    assert abs(count - plan.duration * FPS) <= 1 and count == int(np.floor(plan.duration * FPS + 1e-9)) + 1
    meta, frames = decoded(path)
    assert len(frames) == count and meta["size"] == (WIDTH, HEIGHT)
    assert all(frame.std() > 1.0 for frame in frames)
    # the sway is one period: the arms move away and come back
    assert np.abs(frames[count // 4].astype(int) - frames[0]).mean() > 0.5
    assert sum(c > 0.05 for c in changes(frames)) > len(frames) // 3


def test_planner_view_writes_the_video(plan, tmp_path, capsys) -> None:
    result, video = plan.save(tmp_path / "sway.npz"), tmp_path / "sway.gif"
    assert cli.main(["view", str(result), "--video", str(video), "--fps", "5", "--size", "64x48"]) == 0
    meta, frames = decoded(video)
    assert meta["size"] == (64, 48) and len(frames) == 6
    assert f"wrote {video}: 6 frames at 5 fps" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--video", "out.webm"], "ends in .mp4 or .gif"),
        (["--video", "out.gif", "--size", "64by48"], "--size"),
        (["--video", "out.gif", "--size", "65x48"], "even"),
        (["--video", "out.gif", "--html", "x.html"], "give one"),
        (["--video", "file/out.gif"], "is a file, not a directory"),
    ],
)
def test_planner_view_refuses_bad_video_options_before_loading(tmp_path, capsys, options, message) -> None:
    (tmp_path / "file").write_text("")
    options = [str(tmp_path / o) if o.startswith(("out.", "file/", "x.")) else o for o in options]
    assert cli.main(["view", str(tmp_path / "no_such_result.npz"), *options]) == 2  # the result is not read
    error = capsys.readouterr().err
    assert message in error and "no_such_result" not in error


def test_sizes_are_parsed_or_named() -> None:
    assert parse_size("640x480") == (640, 480)
    for text in ("640", "640x", "x480", "-640x480", "640 x 480", "1e3x480"):
        with pytest.raises(SimulationError) as error:
            parse_size(text)
        assert error.value.name == "size"


def test_frames_take_the_nearest_step() -> None:
    t = np.arange(-100, 401) * 1e-3  # 1 ms steps from -0.1 s to 0.4 s
    steps = frame_steps(t, 10.0)
    np.testing.assert_allclose(t[steps], np.arange(6) * 0.1 - 0.1, atol=1e-12)


@pytest.mark.parametrize(("path", "fps", "width", "height", "name"), [
    ("out.avi", 30, 640, 480, "video"), ("out.mp4", 0, 640, 480, "fps"), ("out.mp4", 30, 641, 480, "width"),
    ("out.gif", 30, 640, 8, "height"), ("out.mp4", 30, 640.5, 480, "width")])  # fmt: skip
def test_bad_video_options_are_named(path, fps, width, height, name) -> None:
    with pytest.raises(SimulationError) as error:
        check_video(path, fps, width, height)
    assert error.value.name == name


def test_too_many_frames_are_refused(plan, tmp_path) -> None:
    with pytest.raises(SimulationError) as error:
        render_plan(None, plan, tmp_path / "plan.mp4", 1e6, WIDTH, HEIGHT)  # before the model is needed
    assert error.value.name == "fps" and not (tmp_path / "plan.mp4").exists()
