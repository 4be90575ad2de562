"""Shared fixtures: the Gazebo frames (tests/fixtures/gazebo_frames) and rendered views."""

from pathlib import Path

import numpy as np
import pytest

GAZEBO = Path(__file__).resolve().parents[2] / "tests" / "fixtures" / "gazebo_frames"


def _read_png(path: Path) -> np.ndarray:
    """PNG → array, with the standard library only (zlib), so the tests need no imaging package."""
    import struct
    import zlib

    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, colour, _, _, interlace = header
    assert depth == 8 and interlace == 0, "only 8-bit non-interlaced PNGs are needed here"
    channels = {0: 1, 2: 3, 6: 4}[colour]
    raw = zlib.decompress(idat)
    stride = width * channels
    out = np.zeros((height, stride), np.uint8)
    prev = np.zeros(stride, np.int32)
    for y in range(height):
        filt = raw[y * (stride + 1)]
        line = np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        if filt == 0:
            cur = line
        elif filt == 2:
            cur = (line + prev) & 255
        else:
            cur = np.zeros(stride, np.int32)
            for x in range(stride):
                a = cur[x - channels] if x >= channels else 0
                b = prev[x]
                c = prev[x - channels] if x >= channels else 0
                if filt == 1:
                    cur[x] = (line[x] + a) & 255
                elif filt == 3:
                    cur[x] = (line[x] + (a + b) // 2) & 255
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                    cur[x] = (line[x] + pred) & 255
        out[y] = cur
        prev = cur
    return out.reshape(height, width, channels)[..., :3] if channels > 1 else out


@pytest.fixture(scope="session")
def gazebo():
    """name → (rgb (H, W, 3) uint8, depth (H, W) float32 metres with NaN)."""
    frames = {}
    for name in ("tomato", "eggplant"):
        rgb = _read_png(GAZEBO / f"{name}_color.png")
        depth = _read_png(GAZEBO / f"{name}_depth.png").astype(np.float32)
        depth[depth == 0] = np.nan  # the 8-bit files store 0 for no return
        frames[name] = (rgb, depth)
    return frames
