"""MuJoCo simulation of planned motions (see :mod:`planner.sim.simulate` for the entry point)."""
