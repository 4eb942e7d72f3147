"""MuJoCo simulation of planned motions (see :mod:`planner.simulate` for the entry point)."""
