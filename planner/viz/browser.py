"""Render a viewer page in headless chromium (Playwright), for tests and images.

Playwright cannot download its own browser here, so it drives Debian's chromium at
:data:`CHROMIUM` with software GL (SwiftShader) and a fresh profile. Only static pages
(file:// URLs) and live pages served on 127.0.0.1 are opened. Playwright is a test
dependency (``cwc-planner[test]``), imported on use.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
import time
import urllib.parse
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.extras import require
from planner.viz.meshcat_viewer import ROBOT_NODE

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
)

_COUNT_MESHES = """([node, atLeast]) => {
  let n = 0;
  viewer.scene_tree.find(["meshcat", node]).object.traverse((o) => { if (o.isMesh) n++; });
  return n >= atLeast ? n : 0;
}"""

_SEEK = """([t, node, visible]) => {
  viewer.animator.pause();
  viewer.animator.seek(t);
  viewer.scene_tree.find(["meshcat", node]).object.visible = visible;
  viewer.set_dirty();
}"""

_TWO_FRAMES = "() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))"

_RESTART = "() => { viewer.animator.reset(); viewer.animator.play(); return viewer.animator.mixer.time; }"

_PLAYED = "([start, seconds]) => viewer.animator.mixer.time - start >= seconds"

_ANIMATOR = """(start) => {
  const a = viewer.animator;
  return {
    played: a.mixer.time - start,
    duration: a.duration,
    playing: a.playing,
    times: a.actions.map((action) => action.time),
    paused: a.actions.map((action) => action.paused),
  };
}"""

_HIDE = """([selector, hidden]) => {
  document.querySelector(selector).style.visibility = hidden ? "hidden" : "";
}"""


@dataclass
class ViewerPage:
    """An open viewer page (static or live) whose robot meshes have all arrived.

    ``render_seconds`` is the time from opening the page to the last robot mesh in the
    scene; ``errors`` collects uncaught JavaScript errors.
    """

    page: Any
    render_seconds: float
    errors: list[str] = field(default_factory=list)

    def robot_meshes(self) -> int:
        """Number of meshes under the robot's node in the three.js scene."""
        return int(self.page.evaluate(_COUNT_MESHES, [ROBOT_NODE, 0]))

    def frame(self, time_s: float, robot_visible: bool = True) -> np.ndarray:
        """RGB screenshot (H, W, 3) of the animation paused at ``time_s`` (s from the start),
        optionally with the robot hidden, taken after two rendered frames."""
        self.page.evaluate(_SEEK, [time_s, ROBOT_NODE, robot_visible])
        self.page.evaluate(_TWO_FRAMES)
        return _rgb(self.page.screenshot())

    def play_for(self, seconds: float, timeout_s: float = 60.0) -> dict[str, Any]:
        """Restart the animation from its start and let it play ``seconds`` (s, by the
        clock of its three.js ``AnimationMixer``); returns the animator's state then:
        ``played`` (s since the restart), ``duration`` (s, the longest clip),
        ``playing``, and per clip action ``times`` (s into the clip) and ``paused``.

        An animation that stops earlier is reported as it is after ``timeout_s``.
        """
        from playwright.sync_api import TimeoutError as PlaywrightTimeout

        start = self.page.evaluate(_RESTART)
        with contextlib.suppress(PlaywrightTimeout):
            self.page.wait_for_function(_PLAYED, arg=[start, seconds], timeout=timeout_s * 1e3)
        return dict(self.page.evaluate(_ANIMATOR, start))

    def element_pixels(self, selector: str) -> tuple[np.ndarray, np.ndarray]:
        """RGB screenshots (H, W, 3) of the element's box, with the element shown and
        hidden (CSS visibility), the animation paused in between."""
        box = self.page.locator(selector).bounding_box()
        self.page.evaluate("() => viewer.animator.pause()")
        shots = []
        for hidden in (False, True):
            self.page.evaluate(_HIDE, [selector, hidden])
            self.page.evaluate(_TWO_FRAMES)
            shots.append(_rgb(self.page.screenshot(clip=box)))
        self.page.evaluate(_HIDE, [selector, False])
        return shots[0], shots[1]


def _rgb(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


class Chromium:
    """Headless chromium (Playwright) with a fresh profile, for opening viewer pages.

    Use as a context manager; Playwright's synchronous API allows one such browser
    per thread, so open several pages in the same one.
    """

    def __init__(self, size: tuple[int, int] = (800, 600)) -> None:
        self.size = size
        self._stack = contextlib.ExitStack()
        self._context: Any = None

    def __enter__(self) -> Chromium:
        require("test", "rendering a page in chromium (planner.viz.browser)")
        from playwright.sync_api import sync_playwright

        if not CHROMIUM.is_file():
            raise FileNotFoundError(f"no chromium at {CHROMIUM} (Debian package `chromium`)")
        with contextlib.ExitStack() as stack:
            playwright = stack.enter_context(sync_playwright())
            profile = stack.enter_context(tempfile.TemporaryDirectory(prefix="chromium-"))
            self._context = playwright.chromium.launch_persistent_context(
                profile,
                executable_path=str(CHROMIUM),
                headless=True,
                args=list(CHROMIUM_ARGS),
                viewport={"width": self.size[0], "height": self.size[1]},
            )
            stack.callback(self._context.close)
            self._stack = stack.pop_all()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def open_static(self, html: str | Path, robot_meshes: int, timeout_s: float = 60.0) -> ViewerPage:
        """Open a static viewer page (see :func:`planner.viz.write_html`) and wait until
        its robot holds ``robot_meshes`` meshes (not a fixed sleep)."""
        return self._open(Path(html).resolve().as_uri(), robot_meshes, timeout_s)

    def open_live(self, url: str, robot_meshes: int, timeout_s: float = 120.0) -> ViewerPage:
        """Open the page of a live viewer server (``vis.url()`` of
        :func:`planner.viz.start_server`) and wait until its robot holds ``robot_meshes``
        meshes, streamed over the server's websocket.

        Raises
        ------
        ValueError
            If ``url`` is not an http URL on 127.0.0.1.
        """
        if not url.startswith("http://") or urllib.parse.urlsplit(url).hostname != "127.0.0.1":
            raise ValueError(f"only a viewer served on http://127.0.0.1 is opened, not {url!r}")
        return self._open(url, robot_meshes, timeout_s)

    def _open(self, url: str, robot_meshes: int, timeout_s: float) -> ViewerPage:
        page = self._context.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        start = time.perf_counter()
        page.goto(url)
        page.wait_for_function(_COUNT_MESHES, arg=[ROBOT_NODE, robot_meshes], timeout=timeout_s * 1e3)
        return ViewerPage(page, time.perf_counter() - start, errors)


@contextlib.contextmanager
def open_static_page(
    html: str | Path, robot_meshes: int, size: tuple[int, int] = (800, 600), timeout_s: float = 60.0
) -> Iterator[ViewerPage]:
    """Open a static viewer page in a new :class:`Chromium` (see :meth:`Chromium.open_static`).

    Raises
    ------
    FileNotFoundError
        If chromium is not at :data:`CHROMIUM`.
    """
    with Chromium(size) as chromium:
        yield chromium.open_static(html, robot_meshes, timeout_s)
