"""fvs_rsi.files: regular files only, size before reading, headers before allocating."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from fvs_rsi.files import FileRefused, check_regular, read_bounded, read_npy, read_png

DEPTH_MODES = ("I;16", "I;16B", "I;16L", "I")


def png_declaring(path: Path, width: int, height: int) -> Path:
    """A PNG whose IHDR declares width x height 16-bit grey pixels, with one tiny IDAT."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(b"\0" * 64))
        + chunk(b"IEND", b"")
    )
    return path


def npy_declaring(
    path: Path, shape: tuple[int, ...], dtype: str = "<u2", data: bytes = b""
) -> Path:
    header = f"{{'descr': '{dtype}', 'fortran_order': False, 'shape': {shape!r}, }}"
    header += " " * ((64 - (10 + len(header) + 1) % 64) % 64) + "\n"
    path.write_bytes(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + data)
    return path


def test_a_fifo_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.xml"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    with pytest.raises(FileRefused, match="a FIFO, not a regular file"):
        read_bounded(fifo, 1000)
    assert time.monotonic() - t0 < 1.0


def test_a_device_is_refused() -> None:
    with pytest.raises(FileRefused, match="/dev/zero: a device, not a regular file"):
        read_bounded("/dev/zero", 1000)


def test_a_directory_and_a_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileRefused, match="a directory"):
        check_regular(tmp_path, 10)
    with pytest.raises(FileRefused, match=r"none\.xml: file not found"):
        read_bounded(tmp_path / "none.xml", 10)


def test_a_large_file_is_refused_before_it_is_read(tmp_path: Path) -> None:
    big = tmp_path / "big.xml"
    with big.open("wb") as fh:
        fh.truncate(200 * 2**20)  # sparse: 200 MB by stat, nothing on disk
    with pytest.raises(FileRefused, match="209715200 bytes, more than the 1048576 bytes"):
        read_bounded(big, 2**20)


def test_a_small_file_is_read_whole(tmp_path: Path) -> None:
    (tmp_path / "a.txt").write_bytes(b"x" * 100)
    assert read_bounded(tmp_path / "a.txt", 100) == b"x" * 100


@pytest.mark.parametrize("side", [60000, 12000])
def test_png_dimensions_are_checked_before_decoding(tmp_path: Path, side: int) -> None:
    path = png_declaring(tmp_path / "bomb.png", side, side)
    with pytest.raises(FileRefused, match=f"declares {side}x{side} pixels.*before decoding"):
        read_png(path, DEPTH_MODES)


def test_a_12000_px_png_costs_no_memory(tmp_path: Path) -> None:
    # In a fresh process: its peak resident size shows whether the pixels were allocated
    # (12000 x 12000 x 16 bit = 288 MB before numpy copied them; 1 GB measured before the fix).
    path = png_declaring(tmp_path / "bomb.png", 12000, 12000)
    code = (
        "import sys\n"
        "from fvs_rsi.files import FileRefused, read_png\n"
        "try:\n    read_png(sys.argv[1], ('I;16',))\nexcept FileRefused:\n    pass\n"
        # VmHWM, not ru_maxrss: the latter keeps the forked parent's peak across exec
        "print(next(l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True
    )
    assert int(out.stdout) < 200_000  # kB: the interpreter with numpy and PIL, no image


def test_a_good_png_reads(tmp_path: Path) -> None:
    from PIL import Image

    depth = np.arange(48 * 64, dtype=np.uint16).reshape(48, 64)
    Image.fromarray(depth).save(tmp_path / "d.png")
    assert np.array_equal(read_png(tmp_path / "d.png", DEPTH_MODES), depth)


@pytest.mark.parametrize(
    ("shape", "dtype", "data", "problem"),
    [
        ((100000, 100000), "<f8", b"", "declares 100000x100000 pixels"),
        ((480, 640), "<u2", b"\0" * 100, "holds 100"),
        ((480, 640, 3), "<u2", b"", "expected a 2-D depth image"),
        ((4, 4), "|O", b"", "not a number type"),
        ((-1, 4), "<u2", b"", "declares 4x-1 pixels"),
    ],
)
def test_npy_headers_are_checked_before_allocating(
    tmp_path: Path, shape: tuple[int, ...], dtype: str, data: bytes, problem: str
) -> None:
    path = npy_declaring(tmp_path / "d.npy", shape, dtype, data)
    with pytest.raises(FileRefused, match=problem):
        read_npy(path)


def test_a_good_npy_reads(tmp_path: Path) -> None:
    depth = np.arange(12, dtype=np.float32).reshape(3, 4)
    np.save(tmp_path / "d.npy", depth)
    assert np.array_equal(read_npy(tmp_path / "d.npy"), depth)
    (tmp_path / "junk.npy").write_bytes(b"not numpy")
    with pytest.raises(FileRefused, match=r"not a valid \.npy header"):
        read_npy(tmp_path / "junk.npy")
