"""The live page's HTTP server: the standard library's, on 127.0.0.1 only.

Routes (JSON in and out; a planner error is ``400 {"error", "kind", "name"}``, never a traceback; so
is a body that is not JSON or is nested more than :data:`MAX_DEPTH` deep; a body over
:data:`MAX_BODY` bytes is ``413``, one without a ``Content-Length`` (chunked) ``411``):

``GET /``, ``GET /static/<file>``
    the page and its script and style (:data:`STATIC`, in the package: the page works offline).
``GET /api/controls``
    :func:`planner.live.controls.describe` of the problem, and the meshcat viewer's URL.
``GET /api/state``
    :meth:`planner.live.session.Session.state` (the page polls it).
``POST /api/solve``, ``POST /api/cancel``, ``POST /api/ghosts``, ``POST /api/save``
    start a solve (cancelling the one under way), cancel, overlay two entries, save one (a
    relative path is taken in the session's ``save_dir``, which ``/api/controls`` gives).
``POST /api/heartbeat``
    the page says it is open.

Requests are answered only when their ``Host`` is this server's loopback address and, for a
POST, when its ``Origin`` (if any) is this page and its body JSON: another web site open in the
same browser can neither read the state (DNS rebinding: wrong ``Host``) nor start a solve or
write a file (a cross-site form cannot send JSON without a preflight, which is refused).

:func:`serve` runs until Ctrl-C, SIGTERM, or the page's heartbeat stops for ``heartbeat_s``
(the last tab was closed), then stops what it started: the solve process, the meshcat server.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
import time
import traceback
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

from planner import checks
from planner.errors import PlannerError, ViewerError
from planner.live.session import Session
from planner.viz.server import HOST, refusal

STATIC = {
    "index.html": "text/html; charset=utf-8",
    "live.js": "text/javascript; charset=utf-8",
    "live.css": "text/css; charset=utf-8",
}
"""The page's files (``planner/live/static/``) and their content types."""
HEARTBEAT_S = 30.0
"""Seconds without a heartbeat after which the server stops (the page beats every 2 s)."""
MAX_BODY = 1 << 20  # bytes of a request body
MAX_DEPTH = 16
"""Levels of nesting of a request's JSON (the page's requests have 5)."""


class LiveServer(ThreadingHTTPServer):
    """A :class:`ThreadingHTTPServer` on ``127.0.0.1:port`` (0: a free port) serving ``session``."""

    daemon_threads = True
    # do not wait for the request threads on close: a page left open holds keep-alive connections
    # whose threads wait for its next request (Ctrl-C would wait for them)
    block_on_close = False

    def __init__(self, session: Session, port: int = 0) -> None:
        super().__init__((HOST, port), LiveHandler)
        self.session = session
        self.last_beat: float | None = None  # time.monotonic() of the last heartbeat

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.server_address[1]}/"


class LiveHandler(BaseHTTPRequestHandler):
    """One request of the page (see the module docstring)."""

    server: LiveServer
    protocol_version = "HTTP/1.1"
    timeout = 60.0  # s an idle keep-alive connection is kept

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        """Quiet: no line per request (the page polls)."""

    def _allowed(self) -> bool:
        origin = self.headers.get("Origin") if self.command == "POST" else None
        why = refusal(self.headers.get("Host"), origin, self.server.server_address[1])
        if why is not None:
            self._send(403, {"error": why})
            return False
        if self.command == "POST":
            if self.headers.get("Content-Type", "").split(";")[0].strip() != "application/json":
                self._send(415, {"error": "a POST body is JSON (Content-Type: application/json)"})
                return False
        return True

    def _send(self, code: int, body: Any, content_type: str = "application/json") -> None:
        data = body if isinstance(body, bytes) else json.dumps(body).encode()
        self.send_response(code)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(data)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.end_headers()
        self.wfile.write(data)

    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        if not self._allowed():
            return
        path = self.path.split("?")[0]
        name = "index.html" if path == "/" else path.removeprefix("/static/")
        session = self.server.session
        if path in ("/", f"/static/{name}") and name in STATIC:
            data = resources.files("planner.live").joinpath("static", name).read_bytes()
            self._send(200, data, STATIC[name])
        elif path == "/api/controls":
            self._answer(lambda: {**session.controls, "viewer": session.viewer_url,
                                  "save_dir": str(session.save_dir)})  # fmt: skip
        elif path == "/api/state":
            self._answer(session.state)
        else:
            self._send(404, {"error": f"no page {path}"})

    def do_POST(self) -> None:  # noqa: N802 - http.server's name
        if not self._allowed():
            return
        if self.headers.get("Transfer-Encoding") is not None:
            self.close_connection = True  # the body is not read: the connection cannot go on
            self._send(411, {"error": "a request body is sent with a Content-Length (not chunked)"})
            return
        try:
            length = int(self.headers.get("Content-Length", "0"))
        except ValueError:
            length = -1
        if not 0 <= length <= MAX_BODY:
            self.close_connection = True
            self._send(413, {"error": f"a request body has at most {MAX_BODY} bytes"})
            return
        try:
            body = json.loads(self.rfile.read(length) or b"{}")
        except (ValueError, UnicodeDecodeError, RecursionError) as exc:  # JSONDecodeError is a ValueError
            why = "nested too deeply" if isinstance(exc, RecursionError) else str(exc)
            self._send(400, {"error": f"the request body is not JSON: {why}", "kind": "JSON", "name": None})
            return
        if _deeper_than(body, MAX_DEPTH):
            self._send(400, {"error": f"the request body is nested more than {MAX_DEPTH} levels deep",
                             "kind": "JSON", "name": None})
            return
        session = self.server.session
        path = self.path.split("?")[0]
        if path == "/api/heartbeat":
            self.server.last_beat = time.monotonic()
            self._send(200, {"ok": True})
        elif path == "/api/solve":
            self._answer(lambda: {"id": session.submit(body).id})
        elif path == "/api/cancel":
            self._answer(lambda: {"cancelled": session.cancel()})
        elif path == "/api/ghosts":
            self._answer(lambda: {"ghosts": session.set_ghosts(_field(body, "ids"))})
        elif path == "/api/save":
            self._answer(lambda: {"path": str(session.save(_field(body, "id"), _field(body, "path")))})
        else:
            self._send(404, {"error": f"no endpoint {path}"})

    def _answer(self, compute: Any) -> None:
        """200 with ``compute()``; 400 with a planner error's message and name; 500 (one line on
        the page, the traceback on the server's terminal) for anything else."""
        try:
            data = json.dumps(compute(), allow_nan=False).encode()
        except PlannerError as exc:
            self._send(400, {"error": str(exc), "kind": type(exc).__name__, "name": exc.name})
            return
        except Exception as exc:  # noqa: BLE001 - a bug: the page gets one line, the terminal the rest
            traceback.print_exc()
            self._send(500, {"error": f"internal error ({type(exc).__name__}); see the server's terminal",
                             "kind": "internal", "name": None})
            return
        self._send(200, data)


def _deeper_than(value: Any, levels: int) -> bool:
    """Whether JSON ``value`` nests lists and objects more than ``levels`` deep (no recursion)."""
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, (dict, list)):
            if depth > levels:
                return True
            stack.extend((child, depth + 1) for child in (item.values() if isinstance(item, dict) else item))
    return False


def _field(body: Any, name: str) -> Any:
    if not isinstance(body, dict) or name not in body:
        raise PlannerError(f"the request needs a field {name!r}", name=name)
    return body[name]


def check_port(port: int) -> int:
    """``port`` if it is a TCP port number, 0 to 65535 (0: a free one), else a :class:`ViewerError`
    naming ``--port``."""
    return checks.integer("--port", port, ViewerError, 0, 65535, note="0: a free port")


def serve(session: Session, port: int = 0, heartbeat_s: float = HEARTBEAT_S, announce: Any = print) -> str:
    """Serve ``session`` on ``127.0.0.1:port`` until Ctrl-C, SIGTERM or ``heartbeat_s`` without a
    heartbeat once the page has been opened; then close the session (solve process, meshcat
    server). ``announce`` is called with the page's URL once it listens. Returns why it stopped.

    Raises
    ------
    ViewerError
        If ``port`` is not a port number (:func:`check_port`) or the page's server cannot listen on
        it (in use); the session is closed.
    """
    try:
        check_port(port)
    except ViewerError:
        session.close()
        raise
    try:
        server = LiveServer(session, port)
    except OSError as exc:
        session.close()
        raise ViewerError(f"cannot serve the live page on {HOST}:{port}: {exc.strerror or exc}",
                          name="--port", value=port) from None
    stop = threading.Event()
    why = ["interrupted"]
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True)
    thread.start()

    def watchdog() -> None:
        while not stop.wait(1.0):
            beat = server.last_beat
            if beat is not None and time.monotonic() - beat > heartbeat_s:
                why[0] = f"the page closed (no heartbeat for {heartbeat_s:g} s)"
                stop.set()

    threading.Thread(target=watchdog, daemon=True).start()
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, signal.default_int_handler) if in_main else None
    try:
        announce(server.url)
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        why[0] = "interrupted"
    finally:
        stop.set()
        server.shutdown()
        server.server_close()
        session.close()
        if in_main:
            signal.signal(signal.SIGTERM, previous)
    print(f"planner live: stopped: {why[0]}", file=sys.stderr, flush=True)
    return why[0]
