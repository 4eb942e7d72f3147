"""MuJoCo simulation of planned motions (see :mod:`planner.sim.simulate` for the entry point).

Needs the extra ``sim`` (MuJoCo, ProxSuite): importing this package without it raises
:class:`planner.errors.MissingExtraError` with the command that installs it.
"""

from planner.extras import require

require("sim", "the MuJoCo simulator (planner simulate, planner.sim)")
