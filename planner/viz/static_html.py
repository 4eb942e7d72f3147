"""Record a meshcat scene in-process and write it as one self-contained HTML file.

:class:`SceneRecorder` stands in for meshcat's ``ViewerWindow``: a
``meshcat.Visualizer(window=SceneRecorder())`` accepts the usual commands but, instead
of sending them to a meshcat server, keeps the scene tree the server would keep
(same rules as ``meshcat.servers.zmqserver``: a new object clears the node's
properties, the latest transform wins). ``Visualizer.static_html()`` then returns a page
with meshcat's viewer JavaScript (bundled in the meshcat package, so it works offline)
and every command, decoded synchronously in scene-tree order with the animation last
(meshcat's own ``static_html`` needs a running server and emits the animation first;
the planner's server, :mod:`planner.viz.server`, answers with this page too).
Every page, static or served live, is :func:`viewer_page`:
it says at the bottom left where the animation controls are (:data:`CONTROLS_HINT`).
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk

VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"

CONTROLS_HINT = "Animation: Open Controls \u25b8 Animations \u25b8 default \u2014 play / pause / time"
"""Where meshcat's animation controls are, shown at the bottom left of every viewer page."""

HINT_ID = "cwc-controls-hint"

_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#{hint_id} {{
  position: fixed; left: 8px; bottom: 8px; z-index: 10; pointer-events: none;
  padding: 4px 8px; border-radius: 4px; background: rgba(0, 0, 0, 0.6); color: #fff;
  font: 13px sans-serif;
}}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="{hint_id}">{hint}</div>
{viewer_script}
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{scene_script}
</script>
</body>
</html>
"""

_REPLAY = """(function () {{
  var commands = [{commands}];
  for (var c = 0; c < commands.length; c++) {{
    var text = atob(commands[c]);
    var bytes = new Uint8Array(text.length);
    for (var i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }}
}})();"""


def viewer_page(title: str, viewer_script: str, scene_script: str) -> str:
    """A meshcat viewer page with the :data:`CONTROLS_HINT` overlay.

    ``viewer_script`` loads meshcat's viewer (an inline ``<script>`` or one with a
    ``src``); ``scene_script`` is JavaScript run once ``viewer`` exists (replaying
    recorded commands, or connecting to a live server).
    """
    return _PAGE.format(
        title=html.escape(title),
        hint_id=HINT_ID,
        hint=html.escape(CONTROLS_HINT),
        viewer_script=viewer_script,
        scene_script=scene_script,
    )


class SceneRecorder:
    """A meshcat window that records the scene instead of talking to a server."""

    def __init__(self, title: str = "cwc-planner") -> None:
        self.title = title
        self.tree = SceneTree()

    def send(self, command: Any) -> None:
        """Apply one meshcat command (``SetObject``, ``SetTransform``, ...) to the scene."""
        data = command.lower()
        kind = data["type"]
        path = [part for part in data["path"].split("/") if part]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise ValueError(f"meshcat command {kind!r} cannot be recorded")

    def get_scene(self) -> str:
        """The scene as a self-contained HTML page (what ``Visualizer.static_html()`` returns)."""
        return scene_page(self.title, self.tree)


def scene_commands(tree: SceneTree) -> list[bytes]:
    """The msgpack-encoded commands that rebuild a meshcat scene tree, in replay order:
    each node's object, properties and transform, depth first, then the animations
    (their clips target nodes that exist by then)."""
    out: list[bytes] = []
    animations: list[bytes] = []
    for node in walk(tree):
        if node.object is not None:
            out.append(node.object)
        out.extend(node.properties)
        if node.transform is not None:
            out.append(node.transform)
        if node.animation is not None:
            animations.append(node.animation)
    return out + animations


def scene_page(title: str, tree: SceneTree) -> str:
    """A meshcat scene tree as one self-contained :func:`viewer_page` (viewer bundled)."""
    encoded = ",\n".join(f'"{base64.b64encode(c).decode()}"' for c in scene_commands(tree))
    viewer_js = f"<script>{VIEWER_JS.read_text()}</script>"
    return viewer_page(title, viewer_js, _REPLAY.format(commands=encoded))


def recording_visualizer(title: str = "cwc-planner") -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` backed by a :class:`SceneRecorder` (no server, no network)."""
    return meshcat.Visualizer(window=SceneRecorder(title))
