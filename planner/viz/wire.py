"""meshcat commands packed for the wire: the bytes of ``umsgpack.packb``, the animation's keys at once.

meshcat-python packs each command with ``umsgpack`` (pure Python, one call per value); a motion's
animation has tens of thousands of key values, so packing it is most of a redraw. :func:`packb`
writes the same bytes (MessagePack: floats as float64, the shortest header of each integer, string,
array, map and extension), and a :class:`Keys` list (an animation track's keys) as one NumPy
record array. :class:`Window` is meshcat's window sending with it.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np
import umsgpack
from meshcat.visualizer import ViewerWindow


class Keys(list):
    """The keys ``[{"time": t, "value": v}, ...]`` of an animation track, with the arrays they came
    from: ``times`` (n,) and ``values`` (n, width) floats or (n,) booleans."""

    def __init__(self, times: np.ndarray, values: np.ndarray) -> None:
        self.times = np.asarray(times, float)
        self.values = np.asarray(values)
        scalar = self.values.dtype == bool
        super().__init__(
            {"time": float(t), "value": bool(v) if scalar else [float(x) for x in v]}
            for t, v in zip(self.times, self.values, strict=True)
        )


def _header(n: int, fix: int, fix_limit: int, codes: tuple[int, int, int]) -> bytes:
    """A length header: ``fix | n`` below ``fix_limit``, else the 8-, 16- or 32-bit form (``0`` in
    ``codes`` where the format has none)."""
    if n < fix_limit:
        return bytes([fix | n])
    for code, size, limit in zip(codes, ("B", "H", "I"), (2**8, 2**16, 2**32), strict=True):
        if code and n < limit:
            return bytes([code]) + struct.pack(">" + size, n)
    raise ValueError(f"a MessagePack length of {n} is too large")


def _array_header(n: int) -> bytes:
    return _header(n, 0x90, 16, (0, 0xDC, 0xDD))


def _keys(keys: Keys) -> bytes:
    """The keys as one record array: per key a map of ``time`` (float64) and ``value`` (an array
    of float64, or a boolean)."""
    scalar = keys.values.dtype == bool
    width = 0 if scalar else keys.values.shape[1]
    if width >= 16:
        raise ValueError(f"an animation value of {width} numbers")
    fields = [("map", "u1"), ("time_key", "S5"), ("time_code", "u1"), ("time", ">f8"), ("value_key", "S6")]
    if scalar:
        fields.append(("value", "u1"))
    else:
        fields += [("array", "u1")] + [(f"{kind}{i}", code) for i in range(width)
                                       for kind, code in (("code", "u1"), ("v", ">f8"))]  # fmt: skip
    records = np.zeros(len(keys.times), np.dtype(fields))
    records["map"], records["time_key"], records["time_code"] = 0x82, b"\xa4time", 0xCB
    records["time"], records["value_key"] = keys.times, b"\xa5value"
    if scalar:
        records["value"] = np.where(keys.values, 0xC3, 0xC2)
    else:
        records["array"] = 0x90 | width
        for i in range(width):
            records[f"code{i}"], records[f"v{i}"] = 0xCB, keys.values[:, i]
    return _array_header(len(records)) + records.tobytes()


def _pack(obj: Any, out: list[bytes]) -> None:
    if obj is None:
        out.append(b"\xc0")
    elif obj is True or obj is False:
        out.append(b"\xc3" if obj else b"\xc2")
    elif isinstance(obj, int):
        out.append(umsgpack.packb(obj))
    elif isinstance(obj, float):
        out.append(b"\xcb" + struct.pack(">d", obj))
    elif isinstance(obj, str):
        data = obj.encode("utf-8")
        out += [_header(len(data), 0xA0, 32, (0xD9, 0xDA, 0xDB)), data]
    elif isinstance(obj, Keys):
        out.append(_keys(obj))
    elif isinstance(obj, (list, tuple)):
        out.append(_array_header(len(obj)))
        for item in obj:
            _pack(item, out)
    elif isinstance(obj, dict):
        out.append(_header(len(obj), 0x80, 16, (0, 0xDE, 0xDF)))
        for key, value in obj.items():
            _pack(key, out)
            _pack(value, out)
    else:  # bytes, extensions (typed arrays): few and large, umsgpack packs them at C speed
        out.append(umsgpack.packb(obj))


def packb(obj: Any) -> bytes:
    """``umsgpack.packb(obj)``, faster for the animation tracks' :class:`Keys`."""
    out: list[bytes] = []
    _pack(obj, out)
    return b"".join(out)


class Window(ViewerWindow):
    """meshcat's window to a server (``zmq_url``), packing the commands with :func:`packb`."""

    def send(self, command: Any) -> None:
        data = command.lower()
        frames = [data["type"].encode("utf-8"), data["path"].encode("utf-8"), packb(data)]
        self.zmq_socket.send_multipart(frames)
        self.zmq_socket.recv()
