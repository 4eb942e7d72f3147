"""meshcat's server, listening on the loopback interface only, in a child process.

meshcat 0.3.2's ``meshcat-server`` binds its ZeroMQ port to 127.0.0.1 but its tornado
web server to every interface (``Application.listen(port)`` without an address). Here
the same bridge (:class:`meshcat.servers.zmqserver.ZMQWebSocketBridge`) listens on
:data:`HOST` only, serves the viewer page of :mod:`planner.viz.static_html` (with the
note on where the animation controls are), and runs in a child
process (:func:`spawn`; by hand: ``python -m planner.viz.server``), which prints the
lines meshcat's own server prints::

    zmq_url=tcp://127.0.0.1:6000
    web_url=http://127.0.0.1:7000/static/

(the first free ports from 6000 and 7000), or ``error=<why>`` if it cannot start.

The server ends with its parent: :func:`spawn` keeps the write end of the child's
stdin, and the child stops when that pipe reaches end of file, which the kernel makes
happen when the parent exits, however it exits (even SIGKILL, when no exit handler
runs). A normal exit also closes the pipe and reaps the child (:func:`atexit`).
"""

from __future__ import annotations

import atexit
import contextlib
import io
import logging
import os
import re
import select
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Any

import tornado.ioloop
import tornado.web
from meshcat.servers.zmqserver import (
    VIEWER_ROOT,
    StaticFileHandlerNoCache,
    WebSocketHandler,
    ZMQWebSocketBridge,
)

from planner.errors import ViewerError
from planner.viz.static_html import scene_page, viewer_page

HOST = "127.0.0.1"
"""The only address the viewer's servers listen on (HTTP and ZeroMQ)."""

START_TIMEOUT_S = 60.0


def loopback_hosts(port: int) -> set[str]:
    """The ``Host`` values a loopback server on ``port`` answers: its address, or ``localhost``,
    with the port. Any other ``Host`` is a request for another name that resolves here (DNS
    rebinding: a foreign web site's page reading this server as its own)."""
    return {f"{HOST}:{port}", f"localhost:{port}"}


def refusal(host: str | None, origin: str | None, port: int) -> str | None:
    """Why a request with these ``Host`` and ``Origin`` headers to the loopback server on ``port``
    is refused, or ``None`` when it is answered: the ``Host`` must be one of
    :func:`loopback_hosts`, and an ``Origin``, when sent, must be a page of this server."""
    hosts = loopback_hosts(port)
    if host not in hosts:
        return "this server answers requests for its loopback address only"
    if origin is not None and origin.removeprefix("http://") not in hosts:
        return f"requests from {origin} are refused"
    return None

_LIVE_SCENE = """try {
  viewer.connect();
} catch (e) {
  console.info("Not connected to the meshcat websocket server: ", e);
}"""


class _LoopbackApplication(tornado.web.Application):
    """A tornado application that listens on :data:`HOST` (meshcat gives no address)."""

    def listen(self, port: int, **kwargs: Any) -> Any:
        return super().listen(port, address=HOST, **kwargs)


class _LoopbackOnly(tornado.web.RequestHandler):
    """Refuses (403) a request whose ``Host`` or ``Origin`` :func:`refusal` refuses."""

    def prepare(self) -> None:
        port = self.application.settings["bridge"].fileserver_port
        why = refusal(self.request.headers.get("Host"), self.request.headers.get("Origin"), port)
        if why is not None:
            raise tornado.web.HTTPError(403, reason=why)


class _StaticHandler(_LoopbackOnly, StaticFileHandlerNoCache):
    """meshcat's static files (the viewer's scripts), for loopback requests only."""


class _QuietWebSocketHandler(_LoopbackOnly, WebSocketHandler):
    """meshcat's websocket handler, for loopback requests only, without its line on stderr per
    opened/closed browser tab."""

    def check_origin(self, origin: str) -> bool:
        """Any origin :func:`refusal` accepts (``prepare`` has checked it with the ``Host``)."""
        return True

    def open(self) -> None:
        self.bridge.websocket_pool.add(self)
        self.bridge.send_scene(self)

    def on_close(self) -> None:
        self.bridge.websocket_pool.discard(self)


class _PageHandler(_LoopbackOnly):
    """The live viewer page: meshcat's ``index.html`` with the controls note."""

    def get(self) -> None:
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
        self.write(viewer_page("cwc-planner", '<script src="main.min.js"></script>', _LIVE_SCENE))


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's ZeroMQ-to-websocket bridge with both servers on :data:`HOST`.

    ``web_url`` is ``http://127.0.0.1:<port>/static/``; the page at that URL is
    :func:`planner.viz.static_html.viewer_page` connected to this server.
    """

    def __init__(self) -> None:
        super().__init__(host=HOST)

    def handle_zmq(self, frames: list[bytes]) -> None:
        """meshcat's commands; ``get_scene`` answers with :func:`scene_page` (the page
        :func:`planner.viz.write_html` writes) instead of meshcat's own."""
        if frames[0] == b"get_scene":
            self.zmq_socket.send(scene_page("cwc-planner", self.tree).encode())
        else:
            super().handle_zmq(frames)

    def make_app(self) -> tornado.web.Application:
        return _LoopbackApplication(
            [
                (r"/static/(?:index\.html)?", _PageHandler),
                (r"/static/(.*)", _StaticHandler, {"path": VIEWER_ROOT}),
                (r"/", _QuietWebSocketHandler, {"bridge": self}),
            ],
            bridge=self,
        )


def serve(stdin_fd: int = 0) -> None:
    """Run a :class:`LoopbackBridge` until ``stdin_fd`` reaches end of file.

    Prints ``zmq_url=...`` and ``web_url=...`` on stdout once both servers listen,
    or ``error=...`` (and exits with status 1) if they cannot.
    """
    logging.getLogger("tornado.access").setLevel(logging.ERROR)  # no line per 404
    busy = io.StringIO()  # meshcat reports each busy port it skips on stderr
    try:
        with contextlib.redirect_stderr(busy):
            bridge = LoopbackBridge()
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises
        skipped = busy.getvalue().count("in use")
        reason = f"{type(exc).__name__}: {exc} ({skipped} busy ports skipped)".replace("\n", " ")
        print(f"error={reason}", flush=True)
        sys.exit(1)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    def parent_gone(fd: int, events: int) -> None:
        if not os.read(fd, 4096):
            bridge.ioloop.stop()

    bridge.ioloop.add_handler(stdin_fd, parent_gone, tornado.ioloop.IOLoop.READ)
    with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C when run by hand
        bridge.run()


@dataclass
class ServerProcess:
    """A running :func:`serve`: its process and the URLs it printed."""

    process: subprocess.Popen
    zmq_url: str
    web_url: str

    def close(self, timeout_s: float = 5.0) -> None:
        """End the server (close its stdin; kill it if it lingers) and reap it."""
        if self.process.stdin is not None and not self.process.stdin.closed:
            self.process.stdin.close()
        try:
            self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def _announcement(process: subprocess.Popen, timeout_s: float) -> str:
    """What the server prints until its ``web_url`` or ``error`` line is complete, it
    closes stdout, or ``timeout_s`` pass."""
    out = b""
    deadline = time.monotonic() + timeout_s
    while not re.search(rb"^(web_url|error)=.*\n", out, flags=re.MULTILINE):
        remaining = deadline - time.monotonic()
        if remaining <= 0 or not select.select([process.stdout], [], [], remaining)[0]:
            break
        chunk = os.read(process.stdout.fileno(), 4096)
        if not chunk:
            break
        out += chunk
    return out.decode(errors="replace")


def spawn(timeout_s: float | None = None) -> ServerProcess:
    """Start :func:`serve` in a child Python and wait for its URLs (at most ``timeout_s``,
    default :data:`START_TIMEOUT_S`).

    The child is in its own session (a Ctrl-C in the terminal reaches only the parent,
    whose exit handlers end it) and ends when this process ends.

    Raises
    ------
    ViewerError
        If the server reports an error, exits, or prints no URL within ``timeout_s``.
    """
    process = subprocess.Popen(
        [sys.executable, "-u", "-c", "from planner.viz.server import serve; serve()"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        start_new_session=True,
    )
    timeout_s = START_TIMEOUT_S if timeout_s is None else timeout_s
    text = _announcement(process, timeout_s)
    urls = dict(re.findall(r"^(zmq_url|web_url)=(\S+)$", text, flags=re.MULTILINE))
    if len(urls) < 2:
        try:  # a server that closed its stdout is exiting: give it a moment for its code
            code = process.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            code = None
        process.kill()
        process.wait()
        error = re.search(r"^error=(.*)$", text, flags=re.MULTILINE)
        if error:
            why = error.group(1)
        elif code is None:
            why = f"it printed no URL within {timeout_s:g} s"
        else:
            why = f"it exited with code {code}"
        raise ViewerError(
            f"could not start a meshcat server on {HOST} (ports 7000+ and 6000+): {why}",
            name="server",
            value=why,
        )
    process.stdout.close()  # the server prints nothing more
    server = ServerProcess(process, urls["zmq_url"], urls["web_url"])
    atexit.register(server.close)
    return server


if __name__ == "__main__":
    serve()
