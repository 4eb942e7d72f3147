"""Videos of a replay: MuJoCo's offscreen renderer, the simulated robot with the planned one as a
translucent ghost over it, encoded by ffmpeg (``imageio-ffmpeg``) as MP4 (H.264) or GIF.

Frames are taken at ``fps`` over the whole run (the settling before the motion, the motion, the
hold after it), each showing the recorded state of the simulation step nearest its time; the
camera follows the robot's root body. Rendering needs an OpenGL context without a display:
:mod:`planner.sim` asks MuJoCo for EGL (``MUJOCO_GL=egl``) when ``MUJOCO_GL`` is unset and there
is no ``DISPLAY``; OSMesa (``MUJOCO_GL=osmesa``) works too where it is installed.
"""

from __future__ import annotations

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
GHOST = (0.25, 0.55, 1.0, 0.35)
"""RGBA of the planned robot drawn over the simulated one."""
DISCARD = 'discardvisual="true"'
"""The compiler setting of :func:`planner.sim.mjcf.urdf_for_mujoco` that a video turns off."""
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
    source = sim.model
    for g in range(source.ngeom):
        body = int(source.geom_bodyid[g])
        parent = spec.worldbody if body == 0 else spec.body(source.body(body).name)
        parent.add_geom(type=mujoco.mjtGeom(int(source.geom_type[g])), size=source.geom_size[g],
                        pos=source.geom_pos[g], quat=source.geom_quat[g], rgba=source.geom_rgba[g],
                        group=SCENERY, contype=0, conaffinity=0)  # fmt: skip
    model = spec.compile()
    names = [model.joint(j).name for j in range(model.njnt)]
    if names != [source.joint(j).name for j in range(source.njnt)]:
        raise SimulationError("the video's model does not have the simulation's joints", name="video")
    return model


def check_video(path: str | Path, fps: float, width: int, height: int) -> Path:
    """The video's path, checked with its frame rate and size before any simulation, and the
    extra ``export`` (its ffmpeg) installed.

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
    require("export", "a video (planner simulate --video)")
    return path


def frame_steps(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the recorded steps (times ``t``, s) nearest ``t[0] + k / fps``, to the end."""
    times = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps
    return np.clip(np.searchsorted(t, times - 0.5 * np.min(np.diff(t))), 0, len(t) - 1)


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
        For a bad path, frame rate or size (:func:`check_video`), or when no OpenGL context
        can be made (the message says how to choose one).
    """
    path = check_video(path, fps, width, height)
    import imageio_ffmpeg

    recording, reference = result.recording, result.reference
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
    steps = frame_steps(recording.t, fps)
    start = reference.t[0]
    codec = {".mp4": {"codec": "libx264", "pix_fmt_out": "yuv420p"},
             ".gif": {"codec": "gif", "pix_fmt_out": "rgb8"}}[path.suffix.lower()]  # fmt: skip
    with atomic_path(path) as tmp:
        writer = imageio_ffmpeg.write_frames(str(tmp), (width, height), fps=fps, macro_block_size=2, **codec)
        writer.send(None)
        try:
            for step in steps:
                data.qpos[:] = recording.qpos[step]
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)  # the subtree CoM the tracking camera looks at
                renderer.update_scene(data, camera, option)
                if planned:
                    time = np.clip(start + recording.t[step], reference.t[0], reference.t[-1])
                    k = int(np.argmin(np.abs(reference.t - time)))
                    ghost.qpos[:] = sim.state_map.to_mujoco(reference.q[k])[0]
                    mujoco.mj_kinematics(model, ghost)
                    scene, first = renderer.scene, renderer.scene.ngeom
                    mujoco.mjv_addGeoms(model, ghost, option, perturb, mujoco.mjtCatBit.mjCAT_DYNAMIC, scene)
                    for i in range(first, scene.ngeom):
                        scene.geoms[i].rgba[:] = GHOST
                writer.send(np.ascontiguousarray(renderer.render()))
        finally:
            writer.close()
            renderer.close()
    return len(steps)
