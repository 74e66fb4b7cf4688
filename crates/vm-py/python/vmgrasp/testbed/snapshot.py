"""Offscreen PNG snapshots of a testbed (needs an OpenGL backend: on a headless machine
Debian's ``libosmesa6`` and ``MUJOCO_GL=osmesa`` set before Python starts)."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import List, Optional, Sequence

import numpy as np

import mujoco

from .model import Testbed


def write_png(path: Path | str, rgb: np.ndarray) -> None:
    """Writes an (H, W, 3) uint8 image as PNG (no imaging library needed)."""
    a = np.ascontiguousarray(rgb, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"need an (H, W, 3) image, not {a.shape}")
    h, w, _ = a.shape
    raw = b"".join(b"\x00" + a[i].tobytes() for i in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    Path(path).write_bytes(png)


class Snapshots:
    """An ``on_phase`` callback for :func:`.protocol.run_trial` that saves one PNG per
    camera at the start of each phase (and at the end)."""

    def __init__(self, directory: Path | str, prefix: str, cameras: Sequence[str] = ("side",), width: int = 480, height: int = 360):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.prefix = prefix
        self.cameras = tuple(cameras)
        self.width, self.height = width, height
        self.renderer: Optional[mujoco.Renderer] = None
        self.files: List[Path] = []
        self._n = 0

    def __call__(self, tb: Testbed, phase: str, t: float) -> None:
        if self.renderer is None:
            try:
                self.renderer = mujoco.Renderer(tb.model, self.height, self.width)
            except Exception as e:  # no GL context
                raise RuntimeError(f"offscreen rendering failed ({e}); on a headless machine install libosmesa6 and set MUJOCO_GL=osmesa") from e
        for cam in self.cameras:
            self.renderer.update_scene(tb.data, camera=cam)
            img = self.renderer.render()
            p = self.dir / f"{self.prefix}_{self._n:02d}_{phase}_{cam}.png"
            write_png(p, img)
            self.files.append(p)
        self._n += 1

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
