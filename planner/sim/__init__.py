"""MuJoCo simulation of planned motions (see :mod:`planner.sim.simulate` for the entry point).

Needs the extra ``sim`` (MuJoCo, ProxSuite): importing this package without it raises
:class:`planner.errors.MissingExtraError` with the command that installs it. Without a display
(no ``DISPLAY``) and unless ``MUJOCO_GL`` says otherwise, MuJoCo renders through EGL.
"""

import os

from planner.extras import require

require("sim", "the MuJoCo simulator (planner simulate, planner.sim)")
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"  # offscreen rendering without a display (planner.sim.video)
