"""Every viewer server the planner starts listens on the loopback interface only.

The kernel's own view decides: the listening TCP sockets in ``/proc/net/tcp`` and
``/proc/net/tcp6`` (state ``0A``), matched by inode with the sockets a process holds
(``/proc/<pid>/fd``). The server is started the way the CLI does (``planner view``
in a subprocess) and in-process (``viz.start_server``), then fetched over HTTP on
127.0.0.1; killing the CLI with SIGKILL (no exit handlers) must not leave it running.
"""

from __future__ import annotations

import ipaddress
import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from test_viz import synthetic_solution

import robots
from planner import viz
from planner.viz.static_html import CONTROLS_HINT

LISTEN = "0A"
START_TIMEOUT_S = 180.0


def decode_address(hex_address: str, family: socket.AddressFamily) -> str:
    """An address of ``/proc/net/tcp*``: 32-bit words in the host's byte order, as hex."""
    raw = bytes.fromhex(hex_address)
    words = [raw[i : i + 4] for i in range(0, len(raw), 4)]
    if sys.byteorder == "little":
        words = [w[::-1] for w in words]
    return socket.inet_ntop(family, b"".join(words))


def listening_sockets() -> dict[int, tuple[str, int]]:
    """``{inode: (address, port)}`` of every listening TCP socket, IPv4 and IPv6."""
    out = {}
    for name, family in (("tcp", socket.AF_INET), ("tcp6", socket.AF_INET6)):
        table = Path("/proc/net") / name
        if not table.exists():  # a kernel without IPv6
            continue
        for line in table.read_text().splitlines()[1:]:
            fields = line.split()
            address, port = fields[1].split(":")
            if fields[3] == LISTEN:
                out[int(fields[9])] = (decode_address(address, family), int(port, 16))
    return out


def socket_inodes(pid: int) -> set[int]:
    """Inodes of the sockets process ``pid`` holds open."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        with_target = re.fullmatch(r"socket:\[(\d+)\]", os.readlink(fd)) if fd.is_symlink() else None
        if with_target:
            inodes.add(int(with_target.group(1)))
    return inodes


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie has ended)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def survivors(pids: list[int], timeout: float) -> list[int]:
    """The ``pids`` still running after waiting up to ``timeout`` s for all of them to end."""
    deadline = time.monotonic() + timeout
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return [p for p in pids if alive(p)]


def kill_all(pids: list[int]) -> None:
    """SIGKILL whichever of ``pids`` still run (a test's clean-up)."""
    for pid in pids:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)


def descendants(pid: int) -> list[int]:
    """Every live process below ``pid`` (children, grandchildren, ...), from ``/proc/*/stat``."""
    parent = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError):
            continue
        parent[int(stat.parent.name)] = int(fields[1])
    found, frontier = [], [pid]
    while frontier:
        children = [p for p, pp in parent.items() if pp in frontier]
        found += children
        frontier = children
    return [p for p in found if alive(p)]


def listening_of(pids: list[int]) -> list[tuple[str, int]]:
    table = listening_sockets()
    return sorted({table[i] for pid in pids for i in socket_inodes(pid) if i in table})


def is_loopback(address: str) -> bool:
    """127.0.0.0/8 or ::1, also as an IPv4-mapped IPv6 address (::ffff:127.0.0.1)."""
    ip = ipaddress.ip_address(address)
    return (getattr(ip, "ipv4_mapped", None) or ip).is_loopback


def assert_loopback_server(pids: list[int], url: str) -> None:
    """Every socket ``pids`` listen on is on 127.0.0.1 or ::1, one of them serves ``url``."""
    listening = listening_of(pids)
    assert len(listening) >= 2, f"expected the HTTP and ZeroMQ ports, found {listening}"
    public = [(a, p) for a, p in listening if not is_loopback(a)]
    assert public == [], f"the viewer server listens beyond the loopback interface: {public}"
    port = int(re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", url).group(1))
    assert ("127.0.0.1", port) in listening, f"{url} is not a port the server listens on: {listening}"
    with urllib.request.urlopen(url, timeout=30) as response:
        page = response.read().decode()
    assert response.status == 200
    assert "new MeshCat.Viewer" in page and "viewer.connect()" in page
    assert CONTROLS_HINT in page, "the served page does not say where the animation controls are"


def test_the_proc_net_decoder_reads_the_kernels_table():
    """Our own listening sockets are found where we put them (the decoder is right)."""
    families = [(socket.AF_INET, "127.0.0.1")]
    if Path("/proc/net/tcp6").exists() and socket.has_ipv6:
        families.append((socket.AF_INET6, "::1"))
    for family, host in families:
        with socket.socket(family, socket.SOCK_STREAM) as s:
            s.bind((host, 0))
            s.listen()
            port = s.getsockname()[1]
            assert (host, port) in listening_of([os.getpid()])
    assert decode_address("00000000", socket.AF_INET) == "0.0.0.0"
    assert not is_loopback("0.0.0.0") and not is_loopback("::") and is_loopback("::ffff:127.0.0.1")


@pytest.fixture(scope="module")
def result_file(tmp_path_factory) -> Path:
    return synthetic_solution(robots.load("talos")).save(tmp_path_factory.mktemp("result") / "sway.npz")


def _read_url(process: subprocess.Popen, deadline: float) -> str:
    """The URL ``planner view`` prints (``meshcat viewer: URL``), read without blocking forever."""
    out = b""
    while time.monotonic() < deadline:
        ready, _, _ = select.select([process.stdout], [], [], 1.0)
        if ready:
            chunk = os.read(process.stdout.fileno(), 4096)
            if not chunk:
                break
            out += chunk
            found = re.search(rb"meshcat viewer: (\S+)", out)
            if found:
                return found.group(1).decode()
        elif process.poll() is not None:
            break
    pytest.fail(f"`planner view` printed no URL (exit code {process.poll()}): {out.decode()}")


def test_planner_view_serves_on_loopback_only_and_dies_with_its_parent(result_file):
    command = [sys.executable, "-m", "planner.cli", "view", str(result_file), "--no-browser"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cli = subprocess.Popen(command, stdout=subprocess.PIPE, env=env)
    servers: list[int] = []
    try:
        url = _read_url(cli, time.monotonic() + START_TIMEOUT_S)
        servers = descendants(cli.pid)
        assert servers, "`planner view` started no server process"
        assert_loopback_server([cli.pid, *servers], url)
        cli.send_signal(signal.SIGKILL)  # no atexit handler runs
        cli.wait(timeout=30)
        left = survivors(servers, 15.0)
        assert left == [], f"the server outlived the killed CLI: {left}"
    finally:
        if cli.poll() is None:
            cli.kill()
            cli.wait()
        kill_all(servers)


def test_start_server_binds_loopback_and_reports_its_real_url():
    vis = viz.start_server()
    server = vis.window.server_proc
    try:
        assert_loopback_server([server.pid, *descendants(server.pid)], vis.url())
    finally:
        server.kill()
        server.wait()


def _http_status(url: str, headers: dict[str, str]) -> int:
    request = urllib.request.Request(url, headers=headers)
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            return response.status
    except urllib.error.HTTPError as error:
        return error.code


def _websocket_status(port: int, host: str, origin: str) -> int:
    """Status of a websocket upgrade request to the viewer's ``/`` (101: switched)."""
    key = "dGhlIHNhbXBsZSBub25jZQ=="
    request = (
        f"GET / HTTP/1.1\r\nHost: {host}\r\nOrigin: {origin}\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
    )
    with socket.create_connection(("127.0.0.1", port), timeout=30) as conn:
        conn.sendall(request.encode())
        status_line = conn.recv(4096).split(b"\r\n", 1)[0].decode()
    return int(status_line.split()[1])


def test_the_viewer_answers_only_requests_for_its_loopback_address():
    """DNS rebinding: a page of another site whose name resolves to 127.0.0.1 sends that name as
    ``Host`` (and its own ``Origin``); the viewer's HTTP and websocket must refuse it, as the live
    page's server does, and answer its own address."""
    vis = viz.start_server()
    server = vis.window.server_proc
    try:
        url = vis.url()
        port = int(re.search(r":(\d+)/", url).group(1))
        own = f"127.0.0.1:{port}"
        assert _http_status(url, {}) == 200
        assert _http_status(url, {"Host": f"localhost:{port}"}) == 200
        assert _http_status(url, {"Host": f"evil.example:{port}"}) == 403
        assert _http_status(url + "main.min.js", {"Host": f"evil.example:{port}"}) == 403
        assert _websocket_status(port, own, f"http://{own}") == 101
        assert _websocket_status(port, f"evil.example:{port}", f"http://evil.example:{port}") == 403
        assert _websocket_status(port, own, "http://evil.example") == 403
    finally:
        server.kill()
        server.wait()
