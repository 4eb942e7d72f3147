"""A real browser renders the static viewer page and plays its animation.

Debian's chromium, driven headless by Playwright (which cannot download its own
browser here), with software GL; see :mod:`planner.viz.browser`. Fails when chromium
or Playwright is missing in CI (``CI=true``), skips otherwise. The browser only ever
opens a file:// URL.
"""

from __future__ import annotations

import importlib.util
import os

import numpy as np
import pytest
from test_viz import DURATION, synthetic_solution

import robots
from planner import viz
from planner.viz import browser
from planner.viz.static_html import CONTROLS_HINT, HINT_ID

SIZE = (800, 600)


def _require(what: str, present: bool) -> None:
    if present:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"{what} is required in CI")
    pytest.skip(f"{what} is not installed")


@pytest.fixture(scope="module")
def robot() -> robots.Robot:
    return robots.load("talos")


def require_browser() -> None:
    _require(str(browser.CHROMIUM), browser.CHROMIUM.is_file())
    _require("playwright (Python)", importlib.util.find_spec("playwright") is not None)


@pytest.fixture(scope="module")
def chromium():
    require_browser()
    with browser.Chromium(SIZE) as chromium:
        yield chromium


@pytest.fixture(scope="module")
def page(chromium, robot, tmp_path_factory):
    html = viz.write_html(synthetic_solution(robot), tmp_path_factory.mktemp("html") / "view.html")
    page = chromium.open_static(html, len(robot.visual_model.geometryObjects))
    yield page
    page.page.close()


def _differs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > 24


def test_robot_meshes_load_and_render(page, robot):
    assert page.robot_meshes() == len(robot.visual_model.geometryObjects)
    assert page.page.evaluate("() => viewer.animator.actions.length") > page.robot_meshes() / 2
    assert page.errors == []
    print(f"static page showed all robot meshes in {page.render_seconds:.1f} s")


def test_seeking_the_animation_moves_the_robot(page):
    times = (0.25 * DURATION, 0.75 * DURATION)  # opposite extremes of the sway
    shots = [page.frame(t) for t in times]
    empty = [page.frame(t, robot_visible=False) for t in times]
    robot = [_differs(shot, bare) for shot, bare in zip(shots, empty, strict=True)]
    pixels = SIZE[0] * SIZE[1]
    for mask in robot:
        assert mask.sum() > 0.02 * pixels, "the robot is not on the screenshot"
    moved = robot[0] ^ robot[1]  # pixels covered by the robot at one time only
    changed = _differs(shots[0], shots[1])
    assert moved.sum() > 0.002 * pixels, "the robot did not move between the two times"
    assert (changed & moved).sum() > 0.8 * moved.sum(), "the frames do not differ where it moved"


def assert_controls_note_visible(page: browser.ViewerPage) -> None:
    hint = page.page.locator(f"#{HINT_ID}")
    assert hint.is_visible() and hint.inner_text() == CONTROLS_HINT
    box = hint.bounding_box()
    assert 0 <= box["x"] and box["x"] + box["width"] <= SIZE[0], "the note is off the screen"
    assert 0 <= box["y"] and box["y"] + box["height"] <= SIZE[1], "the note is off the screen"
    shown, hidden = page.element_pixels(f"#{HINT_ID}")
    assert _differs(shown, hidden).mean() > 0.2, "the note is not drawn over the scene"


def assert_loops(page: browser.ViewerPage) -> None:
    state = page.play_for(1.5 * DURATION)
    assert state["duration"] == pytest.approx(DURATION)
    assert state["played"] >= 1.5 * DURATION and state["playing"], (
        f"the animation stopped at its end instead of looping ({state['played']:.2f} s played,"
        f" playing: {state['playing']})"
    )
    assert not any(state["paused"])
    # every clip wrapped around: its time is the time played modulo the clip's duration
    np.testing.assert_allclose(state["times"], state["played"] % DURATION, atol=1e-6)


def test_the_page_says_where_the_animation_controls_are(page):
    assert_controls_note_visible(page)
    # the path it names is meshcat's: Open Controls, then the Animations folder's "default"
    controls = page.page
    controls.get_by_text("Open Controls", exact=True).click()
    try:
        folder = "ul:has(> li.title:text-is('{}'))"
        default = controls.locator(f"{folder.format('Animations')} {folder.format('default')}")
        assert default.is_visible(), "no Animations > default folder in the open controls"
        for name in ("play", "pause", "time"):
            assert default.locator(f"span.property-name:text-is('{name}')").is_visible(), name
    finally:
        controls.get_by_text("Close Controls", exact=True).click()


def test_the_animation_loops_past_its_end(page):
    assert_loops(page)


def test_the_served_page_shows_the_note_and_loops(chromium, robot):
    """The same on the live page of the viewer server (scene streamed over its websocket)."""
    vis = viz.draw_solution(viz.start_server(), synthetic_solution(robot), robot)
    try:
        live = chromium.open_live(vis.url(), len(robot.visual_model.geometryObjects), timeout_s=300.0)
        try:
            assert_controls_note_visible(live)
            assert_loops(live)
            assert live.errors == []
        finally:
            live.page.close()
    finally:
        vis.window.server_proc.kill()
        vis.window.server_proc.wait()
