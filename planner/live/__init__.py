"""The interactive planning page (``planner live PROBLEM``): edit, re-solve warm-started, compare.

One page on 127.0.0.1 (:mod:`planner.live.server`, the standard library's HTTP server; its
script and style in ``planner/live/static/``, so it works offline) embeds the meshcat viewer
(:func:`planner.viz.start_server`, also on 127.0.0.1) beside controls generated from the
problem (:mod:`planner.live.controls`). The requests are solved in a child process
(:mod:`planner.live.worker`) that keeps its Ipopt while only the NLP's parameters change, warm
from the last successful solution when the NLP layout is the same; a newer request kills the
process of the older one. :mod:`planner.live.session` keeps the history, the progress and the
scene (:class:`planner.viz.meshcat_viewer.Scene`: the robot's meshes sent once).
"""
