"""Videos by MuJoCo's offscreen renderer, encoded by ffmpeg (``imageio-ffmpeg``) as MP4 (H.264)
or GIF: a replay (:func:`render_video`, the simulated robot with the planned one as a
translucent ghost over it) or the plan alone (:func:`render_plan`, its configurations set
kinematically, no physics).

A replay's frames are taken at ``fps`` over the whole run (the settling before the motion, the
motion, the hold after it), each showing the recorded state of the simulation step nearest its
time; a plan's at ``t0 + k / fps`` on the scheme's interpolant (``Solution.sample``). The camera
follows the robot's root body. Rendering needs an OpenGL context without a display:
:mod:`planner.sim` asks MuJoCo for EGL (``MUJOCO_GL=egl``) when ``MUJOCO_GL`` is unset and there
is no ``DISPLAY``; OSMesa (``MUJOCO_GL=osmesa``) works too where it is installed.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from planner import checks
from planner.errors import SimulationError
from planner.extras import require
from planner.files import atomic_path
from planner.sim.mjcf import SimModel, urdf_for_mujoco

SUFFIXES = (".mp4", ".gif")
MAX_SIZE = 4096
"""Largest frame width or height, pixels."""
MAX_FRAMES = 100_000
"""Most frames of one video (55 min at 30 fps)."""
GHOST = (0.25, 0.55, 1.0, 0.35)
"""RGBA of the planned robot drawn over the simulated one."""
DISCARD = 'discardvisual="true"'
"""The compiler setting of :func:`planner.sim.mjcf.urdf_for_mujoco` that a video turns off."""
GIF_PALETTE = "split[a][b];[a]palettegen=stats_mode=single[p];[b][p]paletteuse=new=1:dither=none"
"""ffmpeg's filter of a GIF: each frame its own 256 colours (streamed: no frame is kept), no dithering."""
HEADLIGHT = (0.35, 0.5)
"""Ambient and diffuse intensity of the camera's light."""
VISUAL, SCENERY = 1, 2
"""Geom groups drawn: the URDF's visual geometry (MuJoCo puts it in group 1), the floor and blocks."""


def render_model(sim: SimModel) -> mujoco.MjModel:
    """The model a video draws: the robot of ``sim`` with its URDF's visual meshes (the simulation
    discards them), its free joint first as in ``sim.model`` (same ``qpos`` layout), and the
    floor, terrain blocks and soles of ``sim.model``; nothing collides.

    Raises
    ------
    SimulationError
        If the joints do not come in the order of ``sim.model`` (the states would not map).
    """
    spec = mujoco.MjSpec.from_string(urdf_for_mujoco(sim.robot).replace(DISCARD, 'discardvisual="false"', 1))
    spec.worldbody.first_body().add_freejoint(name="root_joint")
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 0, 0
    light = spec.worldbody.add_light(pos=[0.0, -2.0, 4.0], dir=[0.0, 0.5, -1.0])
    light.diffuse = [0.7, 0.7, 0.7]
    texture, builtin = mujoco.mjtTexture, mujoco.mjtBuiltin
    spec.add_texture(name="sky", type=texture.mjTEXTURE_SKYBOX, builtin=builtin.mjBUILTIN_GRADIENT,
                     rgb1=[0.75, 0.82, 0.9], rgb2=[0.25, 0.3, 0.38], width=256, height=256)  # fmt: skip
    spec.add_texture(name="grid", type=texture.mjTEXTURE_2D, builtin=builtin.mjBUILTIN_CHECKER,
                     rgb1=[0.55, 0.55, 0.58], rgb2=[0.45, 0.45, 0.48], width=64, height=64)  # fmt: skip
    floor = spec.add_material(name="floor", texrepeat=[2.0, 2.0], texuniform=True)  # 0.5 m squares
    floor.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    source = sim.model
    for g in range(source.ngeom):
        body = int(source.geom_bodyid[g])
        parent = spec.worldbody if body == 0 else spec.body(source.body(body).name)
        plane = source.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE
        parent.add_geom(type=mujoco.mjtGeom(int(source.geom_type[g])), size=source.geom_size[g],
                        pos=source.geom_pos[g], quat=source.geom_quat[g], rgba=source.geom_rgba[g],
                        material="floor" if plane else "", group=SCENERY,
                        contype=0, conaffinity=0)  # fmt: skip
    model = spec.compile()
    model.vis.headlight.ambient[:], model.vis.headlight.diffuse[:] = HEADLIGHT
    names = [model.joint(j).name for j in range(model.njnt)]
    if names != [source.joint(j).name for j in range(source.njnt)]:
        raise SimulationError("the video's model does not have the simulation's joints", name="video")
    return model


def check_video(path: str | Path, fps: float, width: int, height: int) -> Path:
    """The video's path, checked with its frame rate and size before any simulation or
    rendering, and the extra ``export`` (its ffmpeg) installed.

    Raises
    ------
    MissingExtraError
        If the extra ``export`` is not installed.
    SimulationError
        A suffix other than ``.mp4`` or ``.gif``; a frame rate that is not positive; a width or
        height that is not an even number of pixels in [16, :data:`MAX_SIZE`] (H.264 takes
        even sizes).
    """
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise SimulationError(f"--video {path}: a video file name ends in .mp4 or .gif", name="video",
                              value=str(path))  # fmt: skip
    checks.positive("fps", fps, SimulationError, note="frames per second")
    for name, size in (("width", width), ("height", height)):
        checks.integer(name, size, SimulationError, low=16, high=MAX_SIZE)
        if size % 2:
            raise SimulationError(f"{name} must be an even number of pixels, got {size}", name=name,
                                  value=size)  # fmt: skip
    require("export", "a video (planner simulate --video, planner view --video)")
    return path


def parse_size(text: str) -> tuple[int, int]:
    """``(width, height)`` of ``WIDTHxHEIGHT`` (``--size 640x480``), pixels; the sizes themselves
    are checked by :func:`check_video`.

    Raises
    ------
    SimulationError
        If ``text`` is not two whole numbers joined by ``x``.
    """
    width, sep, height = str(text).partition("x")
    if not sep or not width.isdigit() or not height.isdigit() or len(text) > 20:
        raise SimulationError(f"--size takes WIDTHxHEIGHT in pixels, e.g. 640x480, got {text!r}",
                              name="size", value=text)  # fmt: skip
    return int(width), int(height)


def frame_times(start: float, end: float, fps: float) -> np.ndarray:
    """The frame times ``start + k / fps`` up to ``end`` (s): ``floor((end - start) fps) + 1``.

    Raises
    ------
    SimulationError
        If that is more than :data:`MAX_FRAMES` frames.
    """
    count = int(np.floor((end - start) * fps + 1e-9)) + 1
    if count > MAX_FRAMES:
        raise SimulationError(f"{end - start:g} s at {fps:g} fps is {count} frames, more than {MAX_FRAMES}",
                              name="fps", value=fps)  # fmt: skip
    return start + np.arange(count) / fps


def frame_steps(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the recorded steps (times ``t``, s) nearest ``t[0] + k / fps``, to the end."""
    times = frame_times(t[0], t[-1], fps)
    return np.clip(np.searchsorted(t, times - 0.5 * np.min(np.diff(t))), 0, len(t) - 1)


def _write(
    sim: SimModel, path: Path, fps: float, width: int, height: int,
    frames: Iterable[tuple[np.ndarray, np.ndarray | None]],
) -> int:  # fmt: skip
    """Render ``frames`` (each the ``qpos`` of the robot and that of a ghost, or None) at
    ``path``, atomically; returns the number of frames."""
    import imageio_ffmpeg

    model = render_model(sim)
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # no display and no EGL/OSMesa: MuJoCo raises several kinds
        raise SimulationError(
            f"cannot render offscreen ({exc}); set MUJOCO_GL=egl (libegl1) or MUJOCO_GL=osmesa "
            "(libosmesa6) before starting", name="video") from exc  # fmt: skip
    data, ghost = mujoco.MjData(model), mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = sim.root_body
    camera.distance, camera.azimuth, camera.elevation = 3.2, 150.0, -15.0
    option, perturb = mujoco.MjvOption(), mujoco.MjvPerturb()
    option.geomgroup[:] = 0
    option.geomgroup[VISUAL] = option.geomgroup[SCENERY] = 1
    codec = {".mp4": {"codec": "libx264", "pix_fmt_out": "yuv420p"},
             ".gif": {"codec": "gif", "pix_fmt_out": "pal8", "output_params": ["-vf", GIF_PALETTE]},
             }[path.suffix.lower()]  # fmt: skip
    count = 0
    with atomic_path(path) as tmp:
        writer = imageio_ffmpeg.write_frames(
            str(tmp), (width, height), fps=fps, macro_block_size=2, ffmpeg_log_level="error", **codec
        )
        writer.send(None)
        try:
            for qpos, ghost_qpos in frames:
                data.qpos[:] = qpos
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)  # the subtree CoM the tracking camera looks at
                renderer.update_scene(data, camera, option)
                if ghost_qpos is not None:
                    ghost.qpos[:] = ghost_qpos
                    mujoco.mj_kinematics(model, ghost)
                    scene, first = renderer.scene, renderer.scene.ngeom
                    mujoco.mjv_addGeoms(model, ghost, option, perturb, mujoco.mjtCatBit.mjCAT_DYNAMIC, scene)
                    for i in range(first, scene.ngeom):
                        scene.geoms[i].rgba[:] = GHOST
                writer.send(np.ascontiguousarray(renderer.render()))
                count += 1
        finally:
            writer.close()
            renderer.close()
    return count


def render_video(
    sim: SimModel, result: Any, path: str | Path, fps: float = 30.0, width: int = 640, height: int = 480,
    planned: bool = True,
) -> int:  # fmt: skip
    """Write the replay ``result`` (a :class:`~planner.sim.simulate.SimResult` of ``sim``) as a
    video at ``path`` (``.mp4`` or ``.gif``, atomically); returns the number of frames.

    ``planned`` draws the plan (``result.reference``, at the same time) as a ghost.

    Raises
    ------
    SimulationError
        For a bad path, frame rate or size (:func:`check_video`), too many frames
        (:func:`frame_times`), or when no OpenGL context can be made (the message says how to
        choose one).
    """
    path = check_video(path, fps, width, height)
    recording, reference = result.recording, result.reference
    steps = frame_steps(recording.t, fps)
    start = reference.t[0]

    def frames() -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
        for step in steps:
            ghost = None
            if planned:
                time = np.clip(start + recording.t[step], reference.t[0], reference.t[-1])
                k = int(np.argmin(np.abs(reference.t - time)))
                ghost = sim.state_map.to_mujoco(reference.q[k])[0]
            yield recording.qpos[step], ghost

    return _write(sim, path, fps, width, height, frames())


def render_plan(
    sim: SimModel, solution: Any, path: str | Path, fps: float = 30.0, width: int = 640, height: int = 480,
) -> int:  # fmt: skip
    """Write the planned motion of ``solution`` (a :class:`~planner.solution.Solution` of
    ``sim.robot``) as a video at ``path`` (``.mp4`` or ``.gif``, atomically): a frame at every
    ``t0 + k / fps`` up to the end, the configuration sampled on the scheme's interpolant
    (``Solution.sample``) and set kinematically; returns the number of frames.

    Raises
    ------
    SimulationError
        As :func:`render_video`.
    """
    path = check_video(path, fps, width, height)
    times = frame_times(float(solution.t[0]), float(solution.t[-1]), fps)
    model = sim.robot.model

    def frames() -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
        for time in times:
            q = solution.sample(np.array([time]), model)["q"][0]
            yield sim.state_map.to_mujoco(q)[0], None

    return _write(sim, path, fps, width, height, frames())
