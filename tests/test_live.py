"""The live planning page (``planner live``): its request handling over HTTP, its solves
(cancellation, warm starts, failures), and the real page in Debian's chromium.

Oracles: the planner's own errors for the same values (``problems.build``), the kernel's view of
processes and listening sockets (``/proc``), pinocchio's CoM of the saved result file, and the
problem's keyframe targets. Tiny problem: ``talos_sway`` with 3 knots per phase. The browser test
fails when chromium or Playwright is missing under ``CI=true`` and skips otherwise.
"""

from __future__ import annotations

import http.client
import json
import os
import re
import select
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_browser import require_browser
from test_loopback import alive, descendants, is_loopback, kill_all, listening_of, survivors

import planner
import problems
import robots
from planner import checks
from planner.cli import main
from planner.errors import PlannerError, ProblemError, ViewerError
from planner.live import controls
from planner.live.server import LiveServer, serve
from planner.live.session import SAVE_DIR, Session
from planner.schemes import SCHEMES
from planner.solution import Solution
from planner.viz import browser, geometry

PROBLEM = "talos_sway"
PARAMS = {"knots": 3}
SOLVE_TIMEOUT_S = 300.0


def call(server: LiveServer, method: str, path: str, body: Any = None,
         headers: dict[str, str] | None = None, raw: bytes | None = None) -> tuple[int, Any]:
    """One request to ``server`` as the page makes it (JSON); returns the status and the JSON."""
    connection = http.client.HTTPConnection("127.0.0.1", server.server_address[1], timeout=60)
    data = raw if raw is not None else None if body is None else json.dumps(body).encode()
    sent = {"Content-Type": "application/json", **(headers or {})}
    connection.request(method, path, body=data, headers=sent)
    response = connection.getresponse()
    payload = response.read()
    connection.close()
    return response.status, json.loads(payload)


@pytest.fixture(scope="module")
def served():
    """A page server without a meshcat viewer, in this process."""
    session = Session(PROBLEM, PARAMS, viewer=False)
    server = LiveServer(session)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server
    server.shutdown()
    server.server_close()
    session.close()


def test_the_controls_are_the_problems_parameters_and_keyframe_targets(served):
    status, controls = call(served, "GET", "/api/controls")
    assert status == 200
    assert controls["save_dir"] == str(served.session.save_dir) == str(Path(SAVE_DIR).resolve())
    described = problems.describe(PROBLEM)
    assert [p["name"] for p in controls["parameters"]] == [p.name for p in described]
    assert [p["unit"] for p in controls["parameters"]] == [p.unit for p in described]
    values = {p["name"]: p["value"] for p in controls["parameters"]}
    assert values["knots"] == 3 and values["mu"] == problems.parameters(PROBLEM)["mu"]
    choices = {p["name"]: p["choices"] for p in controls["parameters"]}
    assert choices["scheme"] == list(SCHEMES)
    problem = problems.build(PROBLEM, **PARAMS)
    assert len(controls["keyframes"]) == len(problem.keyframes)
    for shown, keyframe in zip(controls["keyframes"], problem.keyframes, strict=True):
        expected = [None if np.isnan(x) else x for x in keyframe.com]
        assert shown["com"] == pytest.approx(expected) if None not in expected else shown["com"] == expected
        assert set(shown["frames"]) == set(keyframe.frames)


@pytest.mark.parametrize(
    "params",
    [{"knots": "0"}, {"mu": "abc"}, {"mu": "-0.5"}, {"cwc_scale": "1.5"}, {"nope": "1"}, {"knots": "2.5"}],
)
def test_a_bad_parameter_gets_the_planners_named_error(served, params):
    with pytest.raises(PlannerError) as expected:  # the same values given to the catalogue directly
        typed = {k: checks.literal(k, v, ProblemError) for k, v in params.items()}
        problems.build(PROBLEM, **{**PARAMS, **typed})
    before = len(call(served, "GET", "/api/state")[1]["history"])
    status, answer = call(served, "POST", "/api/solve", {"params": params})
    assert status == 400
    assert answer["kind"] == type(expected.value).__name__
    assert answer["name"] == expected.value.name
    assert answer["error"] == str(expected.value)
    state = call(served, "GET", "/api/state")[1]
    assert state["running"] is None, "a refused request started a solve"
    assert state["history"][-1]["outcome"] == "refused" and len(state["history"]) == before + 1


@pytest.mark.parametrize(
    ("body", "name"),
    [
        ({"keyframes": {"1": {"com": ["", "abc", ""]}}}, "keyframes[1].com.y"),
        ({"keyframes": {"0": {"com": ["", "inf", ""]}}}, "keyframes[0].com.y"),
        ({"keyframes": {"7": {"com": ["", "0", ""]}}}, "keyframes[7]"),
        ({"keyframes": {"0": {"frames": {"head": ["0", "0", "1"]}}}}, "keyframes[0].frames"),
        ({"keyframes": {"0": {"com": ["", "0"]}}}, "keyframes[0].com"),
        ({"ipopt": {"bogus_option": "1"}}, "ipopt.bogus_option"),
        ({"ipopt": {"max_iter": "-3"}}, "ipopt.max_iter"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_a_bad_field_gets_a_named_error_not_a_traceback(served, body, name):
    status, answer = call(served, "POST", "/api/solve", body)
    assert status == 400
    assert answer["name"] == name
    assert answer["kind"] == "ProblemError"
    assert name.split(".")[0].split("[")[0] in answer["error"] and "Traceback" not in answer["error"]


def test_a_body_that_is_not_json_is_refused_by_name(served):
    status, answer = call(served, "POST", "/api/solve", raw=b"{not json")
    assert status == 400 and answer["kind"] == "JSON" and "not JSON" in answer["error"]


@pytest.mark.parametrize(
    ("body", "name"),
    [
        ({"keyframes": {"\u00b2": {"com": ["", "0", ""]}}}, "keyframes[\u00b2]"),  # "²".isdigit()
        ({"keyframes": {"\u0663": {"com": ["", "0", ""]}}}, "keyframes[\u0663]"),  # Arabic-Indic 3
        ({"keyframes": {"1" * 100_000: {"com": ["", "0", ""]}}}, "keyframes[" + "1" * 20 + "...]"),
        ({"params": {"sway": "1" * 100_000}}, "sway"),
        ({"params": {"sway": "(" * 100_000}}, "sway"),
        ({"params": {"sway": "1e300"}}, "com"),
        ({"keyframes": {"0": {"com": ["", "1e300", ""]}}}, "keyframes[0].com"),
        ({"keyframes": {"0": {"com": ["", "1" * 100_000, ""]}}}, "keyframes[0].com.y"),
        ({"params": {"knots": "100000"}}, "variables"),
        ({"ipopt": {"output_file": "/tmp/ipopt.log"}}, "ipopt.output_file"),
        ({"ipopt": {"hsllib": "/tmp/libevil.so"}}, "ipopt.hsllib"),
    ],
)
def test_odd_fields_get_the_planners_error_not_a_500(served, body, name):
    status, answer = call(served, "POST", "/api/solve", body)
    assert status == 400, answer
    assert answer["name"] == name and answer["kind"] == "ProblemError"
    assert call(served, "GET", "/api/state")[1]["running"] is None


@pytest.mark.parametrize(
    ("raw", "why"),
    [
        (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),  # a RecursionError in json.loads
        (b'{"params": {"knots": ' + b"[" * 200 + b"]" * 200 + b"}}", "nested more than 16 levels"),
        (b'{"params": {"knots": ' + b"9" * 5000 + b"}}", "not JSON"),  # int() refuses 5,000 digits
        (b'{"params": {"knots": "\\ud800"}}', "must be"),
    ],
)
def test_a_body_too_deep_or_unreadable_is_a_400_and_the_server_goes_on(served, raw, why):
    status, answer = call(served, "POST", "/api/solve", raw=raw)
    assert status == 400 and why in answer["error"], answer
    assert call(served, "GET", "/api/state")[0] == 200


def test_a_chunked_body_is_refused_not_read_as_empty(served):
    """A chunked body (no Content-Length) is a 411, not an empty body that starts a default solve.
    The request goes out in one write (headers, chunk, end): the server answers after the headers and
    closes, so a client writing the chunks one by one may find the connection closed."""
    before = call(served, "GET", "/api/state")[1]["history"]
    port = served.server_address[1]
    body = b'{"params": {"knots": "4"}}'
    request = (f"POST /api/solve HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
               f"Transfer-Encoding: chunked\r\n\r\n{len(body):x}\r\n").encode() + body + b"\r\n0\r\n\r\n"
    with socket.create_connection(("127.0.0.1", port), timeout=60) as sock:
        sock.sendall(request)
        response = http.client.HTTPResponse(sock)
        response.begin()
        assert response.status == 411 and "Content-Length" in json.loads(response.read())["error"]
    assert call(served, "GET", "/api/state")[1]["history"] == before


@pytest.mark.parametrize(
    ("path", "reason"),
    [
        ("a\0b.npz", "NUL"),
        ("a" * 296 + ".npz", "300 bytes long"),
        ("a/" * 2500 + "x.npz", "a path may have"),
        ("\ud800.npz", "lone surrogate"),
        ("~no-such-user-here/x.npz", "no home directory"),
        ("x.txt", "ends in .npz"),
    ],
)
def test_a_save_path_the_os_cannot_take_is_a_400_naming_path(served, path, reason):
    status, answer = call(served, "POST", "/api/save", {"id": 1, "path": path})
    assert status == 400 and answer["kind"] == "OutputError" and answer["name"] == "path", answer
    assert reason in answer["error"]


LIVE_ODD = ["\u00b2", "-1", "", " ", "nan", "inf", "1e300", "1" * 100_000, "(" * 5000, "\x00", "\ud800",
            None, True, 1e300, -1, [], {}, [[[]]]]  # fmt: skip


def _live_fuzz():
    for value in LIVE_ODD:
        for key in ("knots", "sway", "mu", "robot", "scheme", "no_such_parameter"):
            yield "/api/solve", {"params": {key: value}}
        yield "/api/solve", {"keyframes": {"0": {"com": [value, "", ""]}}}
        yield "/api/solve", {"keyframes": {"0": {"frames": {"left_sole_link": [value, "", ""]}}}}
        yield "/api/solve", {"keyframes": {"0": value}}
        yield "/api/solve", {"ipopt": {"max_iter": value, "tol": "1e-6"}}
        yield "/api/solve", {"ipopt": {"tol": value, "max_iter": "5"}}
        yield "/api/solve", {"params": value}
        yield "/api/ghosts", {"ids": value}
        yield "/api/save", {"id": value, "path": "x.npz"}
        yield "/api/save", {"id": 1, "path": value}


def test_fuzz_every_field_of_the_api_gets_200_or_a_named_400(served):
    """Every odd value in every field of every endpoint: answered 200 or 400 with the planner's
    error and its name (never a 500, never a dropped connection); a solve it starts is cancelled."""
    for path, body in _live_fuzz():
        status, answer = call(served, "POST", path, body)
        assert status in (200, 400), (path, str(body)[:200], answer)
        if status == 400:
            assert answer["kind"] != "internal" and answer["error"], (path, str(body)[:200], answer)
        elif path == "/api/solve":
            assert call(served, "POST", "/api/cancel", {})[0] == 200
    assert call(served, "GET", "/api/state")[0] == 200


def test_requests_for_other_hosts_other_origins_or_without_json_are_refused(served):
    before = call(served, "GET", "/api/state")[1]["history"]
    assert call(served, "GET", "/api/state", headers={"Host": "evil.example"})[0] == 403  # DNS rebinding
    status, _ = call(served, "POST", "/api/solve", {}, headers={"Origin": "http://evil.example"})
    assert status == 403
    status, _ = call(served, "POST", "/api/solve", {}, headers={"Content-Type": "text/plain"})
    assert status == 415  # what a cross-site form can send without a preflight
    assert call(served, "GET", "/api/state")[1]["history"] == before, "a refused request was recorded"


def test_the_page_and_its_files_are_served_from_the_package(served):
    connection = http.client.HTTPConnection("127.0.0.1", served.server_address[1], timeout=30)
    for path, marker in (("/", b"/static/live.js"), ("/static/live.js", b"/api/solve"),
                         ("/static/live.css", b"#viewer")):
        connection.request("GET", path)
        response = connection.getresponse()
        assert response.status == 200 and marker in response.read()
    connection.request("GET", "/static/../server.py")
    response = connection.getresponse()
    assert response.status == 404
    response.read()
    connection.close()


def _wait(session: Session, timeout_s: float = SOLVE_TIMEOUT_S) -> dict[str, Any]:
    """The last entry once no solve runs."""
    deadline = time.monotonic() + timeout_s
    while session.state()["running"] is not None:
        assert time.monotonic() < deadline, "the solve did not end"
        time.sleep(0.2)
    return session.state()["history"][-1]


def _moved(index: int, axis: int, delta: float) -> dict[str, Any]:
    """A request moving one axis of keyframe ``index``'s CoM target by ``delta`` (m)."""
    com = problems.build(PROBLEM, **PARAMS).keyframes[index].com
    texts = ["" if np.isnan(x) else repr(float(x) + (delta if i == axis else 0.0)) for i, x in enumerate(com)]
    return {"keyframes": {str(index): {"com": texts}}}


def test_a_newer_request_cancels_the_older_solve_then_warm_and_cold_restarts(tmp_path, monkeypatch):
    session = Session(PROBLEM, PARAMS, viewer=False, save_dir=tmp_path / "saves")
    try:
        session.submit({"params": {"mu": "0.7"}})
        deadline = time.monotonic() + SOLVE_TIMEOUT_S
        while not (running := session.state()["running"] or {}).get("stage", "").startswith("solving"):
            assert running or session.state()["running"], session.state()["history"][-1]
            assert time.monotonic() < deadline
            time.sleep(0.1)
        older = running["pid"]
        assert alive(older)
        session.submit({})  # cancels the older one before it returns
        assert not alive(older), "the cancelled solve process still runs"
        first, second = session.state()["history"][-2:]
        assert first["outcome"] == "cancelled" and second["outcome"] == "running"
        cold = _wait(session)
        assert cold["outcome"] == "solved" and cold["start"] == "cold: first solve"
        assert cold["solver"] == "created"  # the cancelled solve's process is gone, and its Ipopt
        # a relative save path goes to the session's save_dir, wherever the working directory is now
        monkeypatch.chdir("/")
        saved = session.save(cold["id"], "sub/cold.npz")
        assert saved == tmp_path / "saves" / "sub" / "cold.npz"
        assert Solution.load(saved).stats["iterations"] == cold["iterations"]
        assert session.save(cold["id"], str(tmp_path / "abs.npz")) == tmp_path / "abs.npz"

        moved = _moved(0, 1, 0.01)  # the CoM target of the first keyframe 1 cm further
        session.submit(moved)
        warm = _wait(session)
        assert warm["outcome"] == "solved" and warm["start"] == "warm" and warm["solver"] == "kept"
        solution = session.entry(warm["id"]).solution
        keyframe = solution.keyframes[0]
        com = geometry.com_positions(robots.load(solution.robot).model, np.array([keyframe["q"]]))[0]
        assert abs(com[1] - keyframe["com"][1]) <= keyframe["tolerance"] + 1e-6
        # the kept Ipopt, fed the moved problem's numbers, reaches a fresh transcription's optimum
        request = controls.read_request({**moved, "params": {"knots": "3"}})
        fresh = planner.solve(controls.build(PROBLEM, request), verbose=False)
        assert fresh.success
        assert warm["objective"] == pytest.approx(fresh.stats["objective"], rel=1e-4)

        # more knots: another NLP, solved cold and said so; 2 iterations cannot converge: a failure
        session.submit({"params": {"knots": "4"}, "ipopt": {"max_iter": "2"}})
        failed = _wait(session)
        assert failed["outcome"] == "failed" and failed["start"].startswith("cold: the NLP changed")
        assert failed["solver"] == "created"
        assert failed["status"] == "Maximum_Iterations_Exceeded"
        assert "worst violated constraint" in failed["message"]
        state = session.state()
        assert state["stale"] and state["shown"]["id"] == warm["id"], "the last good motion is not kept"
    finally:
        session.close()


# ---------------------------------------------------------------------------- the real page
def _read_url(process: subprocess.Popen, timeout_s: float) -> str:
    out, deadline = b"", time.monotonic() + timeout_s
    while time.monotonic() < deadline and process.poll() is None:
        if select.select([process.stdout], [], [], 1.0)[0]:
            chunk = os.read(process.stdout.fileno(), 4096)
            out += chunk
            found = re.search(rb"open (http://\S+)", out)
            if found:
                return found.group(1).decode()
    pytest.fail(f"`planner live` printed no URL (exit code {process.poll()}): {out.decode()}")


def _state(url: str) -> dict[str, Any]:
    with urllib.request.urlopen(url + "api/state", timeout=60) as response:
        return json.loads(response.read())


def _row(page: Any, entry: int, outcome: str = "solved") -> dict[str, str]:
    """The history row of ``entry`` once it reads ``outcome`` (its cells by class)."""
    selector = f"#history tr[data-id='{entry}']"
    page.wait_for_function(
        "([s, o]) => { const r = document.querySelector(s); return r && r.classList.contains(o); }",
        arg=[selector, outcome], timeout=SOLVE_TIMEOUT_S * 1e3,
    )
    return page.eval_on_selector(selector, _CELLS)


_PROGRESS = (
    "() => /iteration \\d+ +inf_pr \\S+ +inf_du \\S+/"
    ".test(document.querySelector('#progress').textContent)"
)
_CELLS = "r => Object.fromEntries([...r.cells].map(c => [c.className, c.textContent]))"

_COMPARED_MESHES = """() => {
  const node = viewer.scene_tree.find(["meshcat", "compare"]);
  let n = 0;
  node.object.traverse((o) => { if (o.isMesh) n++; });
  return n;
}"""


def test_the_page_in_chromium_warm_resolve_named_error_save_ghosts_loopback(tmp_path):
    require_browser()
    from playwright.sync_api import sync_playwright

    # a redraw of the scene can hold the page's event loop, its heartbeats too, for many seconds on
    # a loaded machine: the server must not take that for a closed page
    heartbeat = 60.0
    command = [sys.executable, "-m", "planner.cli", "live", PROBLEM, "-p", "knots=3",
               "--heartbeat", str(heartbeat)]
    cli = subprocess.Popen(command, stdout=subprocess.PIPE, env=dict(os.environ, OMP_NUM_THREADS="1"))
    started: list[int] = []
    try:
        url = _read_url(cli, SOLVE_TIMEOUT_S)
        with sync_playwright() as playwright:
            chromium = playwright.chromium.launch(executable_path=str(browser.CHROMIUM), headless=True,
                                                  args=list(browser.CHROMIUM_ARGS))
            page = chromium.new_page(viewport={"width": 1280, "height": 900})
            # the meshcat iframe shares the page's renderer: parsing a redrawn scene (8 MB of robot
            # meshes, more with ghosts) can hold the page's event loop for many seconds when loaded
            page.set_default_timeout(SOLVE_TIMEOUT_S * 1e3)
            page.goto(url)
            page.wait_for_selector("#kf-0-com-y")
            assert page.inner_text("#save-dir") == f"(relative to {Path(SAVE_DIR).resolve()})"
            page.click("#solve")
            page.wait_for_function(_PROGRESS, timeout=SOLVE_TIMEOUT_S * 1e3)  # Ipopt's, while it runs
            cold = _row(page, 1)
            status = page.inner_text("#status")
            assert f"{cold['iterations']} iterations" in status and "CWC margin left" in status, status
            before = json.loads(page.get_attribute("#com-plot", "data-com"))
            started = descendants(cli.pid)
            listening = listening_of([cli.pid, *started])  # page, meshcat HTTP and ZeroMQ
            port = int(url.rsplit(":", 1)[1].strip("/"))
            assert ("127.0.0.1", port) in listening and len(listening) >= 3, listening
            assert [a for a, _ in listening if not is_loopback(a)] == [], listening

            target = float(page.input_value("#kf-0-com-y")) + 0.01  # the CoM 1 cm further out
            page.fill("#kf-0-com-y", repr(target))
            page.click("#solve")
            warm = _row(page, 2)
            assert warm["start"] == "warm" and cold["start"].startswith("cold")
            page.wait_for_function("(old) => document.querySelector('#com-plot').dataset.com !== old",
                                   arg=json.dumps(before))
            after = json.loads(page.get_attribute("#com-plot", "data-com"))
            assert len(after) == len(before)
            assert max(abs(a[2] - b[2]) for a, b in zip(after, before, strict=True)) > 0.005  # CoM y, m

            page.fill("#param-knots", "two")
            page.click("#solve")
            page.wait_for_selector("#error:not([hidden])")
            error = page.inner_text("#error")
            assert "ProblemError (knots)" in error and "must be an integer" in error
            assert "Traceback" not in error
            assert "bad" in page.get_attribute("#param-knots", "class")
            page.fill("#param-knots", "3")

            saved = tmp_path / "live.npz"
            page.fill("#save-path", str(saved))
            page.click("#history tr[data-id='2'] button.save")
            page.wait_for_function("() => document.querySelector('#saved').textContent.startsWith('saved')")
            solution = Solution.load(saved)
            assert solution.stats["iterations"] == int(warm["iterations"])
            keyframe = solution.keyframes[0]
            com = geometry.com_positions(robots.load(solution.robot).model, np.array([keyframe["q"]]))[0]
            assert abs(com[1] - target) <= keyframe["tolerance"] + 1e-6  # pinocchio: the moved target holds

            for picked in ([1], [1, 2]):
                ghost = f"#history tr[data-id='{picked[-1]}'] input.ghost"
                page.click(ghost)  # a click (the table is redrawn as the state changes)
                deadline = time.monotonic() + SOLVE_TIMEOUT_S
                while _state(url)["ghosts"] != picked:
                    assert time.monotonic() < deadline, _state(url)["ghosts"]
                    time.sleep(0.5)
                page.wait_for_function("(s) => document.querySelector(s).checked", arg=ghost)
            viewer = next(f for f in page.frames if f != page.main_frame and "/static/" in f.url)
            viewer.wait_for_function(f"() => ({_COMPARED_MESHES})() > 0", timeout=SOLVE_TIMEOUT_S * 1e3)

            page.fill("#kf-0-com-y", repr(target + 0.02))  # 2 cm more, and 1 iteration: a failure
            page.check("#auto")  # a change re-solves by itself
            page.fill("#ipopt-max_iter", "1")
            page.press("#ipopt-max_iter", "Tab")
            failed = _row(page, 4, "failed")  # entry 3 was the refused "two"
            assert failed["start"] == "warm" and failed["iterations"] == "1"
            page.wait_for_selector("#scene.stale")  # the last good motion, greyed
            assert "worst violated constraint" in page.inner_text("#status")
            chromium.close()  # the page is gone: its heartbeat stops
        cli.wait(timeout=heartbeat + 30)
        assert survivors(started, 15) == [], "processes outlived the closed page"
    finally:
        if cli.poll() is None:
            cli.send_signal(signal.SIGKILL)
            cli.wait()
        kill_all(started)


def test_ctrl_c_stops_the_page_server_and_everything_it_started():
    command = [sys.executable, "-m", "planner.cli", "live", PROBLEM, "-p", "knots=3"]
    cli = subprocess.Popen(command, stdout=subprocess.PIPE, env=dict(os.environ, OMP_NUM_THREADS="1"))
    started: list[int] = []
    try:
        url = _read_url(cli, SOLVE_TIMEOUT_S)
        port = int(url.rsplit(":", 1)[1].strip("/"))
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        connection.request("POST", "/api/solve", body=b"{}", headers={"Content-Type": "application/json"})
        assert connection.getresponse().status == 200
        deadline = time.monotonic() + SOLVE_TIMEOUT_S
        while len(started := descendants(cli.pid)) < 3:  # meshcat server, fork server, solve process
            assert time.monotonic() < deadline, started
            time.sleep(0.2)
        cli.send_signal(signal.SIGINT)
        assert cli.wait(timeout=60) == 0
        assert survivors(started, 15) == []
    finally:
        if cli.poll() is None:
            cli.kill()
            cli.wait()
        kill_all(started)


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGHUP])
def test_a_killed_page_server_leaves_no_process_behind(signum):
    """SIGKILL runs no exit handler and SIGHUP none by default: the solve process (mid-way through
    a transcription of minutes), the fork server and the meshcat server must still end, by
    themselves, once the server is gone (checked in /proc)."""
    command = [sys.executable, "-m", "planner.cli", "live", PROBLEM, "-p", "knots=3"]
    # knots=2000 (756k variables) is over the size limit: the environment lifts it for the page
    environment = dict(os.environ, OMP_NUM_THREADS="1", PLANNER_MAX_VARIABLES="0")
    cli = subprocess.Popen(command, stdout=subprocess.PIPE, env=environment)
    started: list[int] = []
    try:
        url = _read_url(cli, SOLVE_TIMEOUT_S)
        port = int(url.rsplit(":", 1)[1].strip("/"))
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        body = json.dumps({"params": {"knots": "2000"}}).encode()
        connection.request("POST", "/api/solve", body=body, headers={"Content-Type": "application/json"})
        assert connection.getresponse().status == 200
        deadline = time.monotonic() + SOLVE_TIMEOUT_S
        while len(started := descendants(cli.pid)) < 3:  # meshcat server, fork server, solve process
            assert time.monotonic() < deadline, started
            time.sleep(0.2)
        time.sleep(1.0)  # well into the transcription
        cli.send_signal(signum)
        cli.wait(timeout=60)
        assert survivors(started, 30) == [], "processes outlived the killed page server"
    finally:
        if cli.poll() is None:
            cli.kill()
            cli.wait()
        kill_all(started)


def test_path_of_a_saved_entry_must_be_an_npz_file(tmp_path):
    session = Session(PROBLEM, PARAMS, viewer=False)
    try:
        with pytest.raises(PlannerError) as refused:
            session.submit({"params": {"knots": "0"}})
        entry = session.state()["history"][-1]["id"]
        with pytest.raises(PlannerError) as no_motion:
            session.save(entry, str(tmp_path / "x.npz"))
        assert no_motion.value.name == "id" and refused.value.name == "intervals_per_phase"
        with pytest.raises(PlannerError) as unknown:
            session.save(99, str(tmp_path / "x.npz"))
        assert unknown.value.name == "id"
        assert not Path(tmp_path / "x.npz").exists()
    finally:
        session.close()


def test_a_busy_port_is_a_named_error():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ViewerError) as refused:
            serve(Session(PROBLEM, PARAMS, viewer=False), port=port)
    assert refused.value.name == "--port" and str(port) in str(refused.value)


@pytest.mark.parametrize("port", [-1, 70000, 65536])
def test_a_port_out_of_range_is_a_named_error_before_anything_starts(port, capsys):
    """``planner live --port -1|70000`` was bind()'s OverflowError, after the meshcat server started."""
    session = Session(PROBLEM, PARAMS, viewer=False)
    with pytest.raises(ViewerError) as refused:
        serve(session, port=port)
    assert refused.value.name == "--port" and "[0, 65535]" in str(refused.value)
    assert main(["live", PROBLEM, "--port", str(port)]) == 2
    captured = capsys.readouterr()
    assert "planner live: error: --port must be an integer in [0, 65535]" in captured.err
    assert "starting the meshcat viewer" not in captured.out


def test_a_request_while_a_finished_solve_is_recorded_keeps_the_solve_process(monkeypatch):
    """A request that arrives after a solve's outcome, while the page still records it, is served
    by the same (idle) process with its Ipopt: the finished solve is not cancelled."""
    session = Session(PROBLEM, PARAMS, viewer=False)
    recording, release = threading.Event(), threading.Event()
    record = Session._record

    def slow_record(self, entry, solution, start):
        recording.set()
        release.wait(60)
        record(self, entry, solution, start)

    monkeypatch.setattr(Session, "_record", slow_record)
    timer = threading.Timer(10.0, release.set)  # a submit waiting on the recording thread ends too
    try:
        session.submit({})
        assert recording.wait(SOLVE_TIMEOUT_S), "the first solve did not finish"
        pid = session._worker.process.pid
        monkeypatch.setattr(Session, "_record", record)
        timer.start()
        session.submit({})
        release.set()
        second = _wait(session)
        first = session.state()["history"][-2]
        assert first["outcome"] == "solved", first
        assert second["outcome"] == "solved" and second["solver"] == "kept", second
        assert session._worker.process.pid == pid
    finally:
        release.set()
        timer.cancel()
        session.close()
