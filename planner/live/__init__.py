"""The interactive planning page (``planner live PROBLEM``): edit, re-solve warm-started, compare.

One page on 127.0.0.1 (:mod:`planner.live.server`, the standard library's HTTP server; its
script and style in ``planner/live/static/``, so it works offline) embeds the meshcat viewer
(:func:`planner.viz.start_server`, also on 127.0.0.1) beside controls generated from the
problem (:mod:`planner.live.controls`). Each request is solved in a child process
(:mod:`planner.live.worker`), warm from the last successful solution when the NLP layout is the
same; a newer request terminates the older one. :mod:`planner.live.session` keeps the history,
the progress and the scene.
"""
