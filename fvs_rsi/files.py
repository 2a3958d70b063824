"""Reading a user's file without letting the file decide how much is read.

Every file the CLI or the service reads (config, RSI_EthernetConfig.xml, context files, depth
images, recordings) goes through here first: it must be a regular file (a FIFO would block the
reader forever, /dev/zero would feed it without end), its size is taken with fstat on the open
descriptor before anything is read, and the read stops one byte past the limit. Image headers
(PNG dimensions, .npy shape and dtype) are checked before any pixel is decoded, so a forged
header cannot make the process allocate gigabytes. Each refusal is a FileRefused whose message
names the file and the problem in one line.
"""

from __future__ import annotations

import math
import os
import stat
import struct
from typing import IO, Any

import numpy as np

from fvs_rsi.errors import FvsRsiError

MiB = 1 << 20
# The largest depth image accepted: the D435's largest depth mode is 1280x720; 4096 on a side
# leaves room for other cameras while a 16-bit frame stays under 32 MiB.
MAX_IMAGE_SIDE_PX = 4096
MAX_IMAGE_BYTES = 64 * MiB
MAX_RECORDING_BYTES = 64 * 1024 * MiB  # a recording: librealsense streams it, never whole
MAX_TEXT_BYTES = MiB  # config, RSI_EthernetConfig.xml, intrinsics JSON: a few kB in practice
MAX_CONTEXT_BYTES = 4 * MiB  # an .rsix with RSIVisual's blueprint collection is ~120 kB


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class FileRefused(FvsRsiError, ValueError):
    """A file that is missing, not a regular file, too large or has an implausible header."""


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def open_regular(path: str | os.PathLike[str], max_bytes: int) -> tuple[IO[bytes], int]:
    """Open ``path`` for reading: (binary file object, size in bytes). O_NONBLOCK so that
    opening a FIFO does not wait for a writer; the check is on the opened descriptor, so the
    file cannot be swapped for a FIFO between the check and the read."""
    where = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise FileRefused(f"{where}: file not found") from None
    except OSError as exc:
        raise FileRefused(f"{where}: cannot open: {exc.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise FileRefused(f"{where}: {_kind(info.st_mode)}, not a regular file: refused")
        if info.st_size > max_bytes:
            raise FileRefused(
                f"{where}: {info.st_size} bytes, more than the {max_bytes} bytes accepted"
            )
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb"), info.st_size
    except BaseException:
        os.close(fd)
        raise


def read_bounded(path: str | os.PathLike[str], max_bytes: int) -> bytes:
    """The whole file, at most ``max_bytes`` of it (a file growing while read is refused)."""
    fh, _ = open_regular(path, max_bytes)
    with fh:
        try:
            data = fh.read(max_bytes + 1)
        except OSError as exc:
            raise FileRefused(f"{path}: cannot read: {exc.strerror}") from None
    if len(data) > max_bytes:
        raise FileRefused(f"{path}: more than the {max_bytes} bytes accepted")
    return data


def check_regular(path: str | os.PathLike[str], max_bytes: int) -> int:
    """For files another library opens itself (librealsense recordings): regular, bounded."""
    fh, size = open_regular(path, max_bytes)
    fh.close()
    return size


def _check_side(where: str, width: int, height: int) -> None:
    if not (0 < width <= MAX_IMAGE_SIDE_PX and 0 < height <= MAX_IMAGE_SIDE_PX):
        raise FileRefused(
            f"{where}: image declares {width}x{height} pixels, more than "
            f"{MAX_IMAGE_SIDE_PX}x{MAX_IMAGE_SIDE_PX}: refused before decoding"
        )


def read_png(path: str | os.PathLike[str], modes: tuple[str, ...]) -> np.ndarray:
    """A PNG whose size and mode are checked from its header before it is decoded."""
    from PIL import Image, UnidentifiedImageError

    where = str(path)
    fh, _ = open_regular(path, MAX_IMAGE_BYTES)
    with fh:
        _check_side(where, *_png_size(fh.read(24), where))  # from IHDR, before PIL sees it
        fh.seek(0)
        try:
            with Image.open(fh, formats=("PNG",)) as img:
                if img.mode not in modes:
                    raise FileRefused(f"{where}: not a 16-bit single-channel PNG (mode {img.mode})")
                return np.array(img)
        except FileRefused:
            raise
        except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
            raise FileRefused(f"{where}: cannot read as PNG: {exc}") from None


def _png_size(head: bytes, where: str) -> tuple[int, int]:
    """(width, height) from a PNG's first chunk, which the format requires to be IHDR."""
    if len(head) < 24 or head[:8] != _PNG_SIGNATURE or head[12:16] != b"IHDR":
        raise FileRefused(f"{where}: cannot read as PNG: no PNG signature and IHDR chunk")
    width, height = struct.unpack(">II", head[16:24])
    return width, height


def read_npy(path: str | os.PathLike[str]) -> np.ndarray:
    """A 2-D numeric .npy array whose header (shape, dtype) is checked against the file's
    size and the image limits before the array is allocated."""
    where = str(path)
    fh, size = open_regular(path, MAX_IMAGE_BYTES)
    with fh:
        try:
            shape, dtype = _npy_header(fh)
        except (ValueError, OSError, EOFError, SyntaxError) as exc:
            raise FileRefused(f"{where}: not a valid .npy header: {exc}") from None
        if dtype.hasobject or dtype.kind not in "uif":
            raise FileRefused(f"{where}: .npy dtype {dtype} is not a number type")
        if len(shape) != 2:
            raise FileRefused(f"{where}: expected a 2-D depth image, got shape {shape}")
        height, width = shape
        _check_side(where, width, height)
        need = math.prod(shape) * dtype.itemsize
        if size - fh.tell() < need:
            raise FileRefused(
                f"{where}: header says {shape} {dtype} ({need} bytes) but the file holds "
                f"{size - fh.tell()}"
            )
        fh.seek(0)
        try:
            return np.lib.format.read_array(fh, allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            raise FileRefused(f"{where}: cannot read as .npy: {exc}") from None


def _npy_header(fh: IO[bytes]) -> tuple[tuple[int, ...], np.dtype[Any]]:
    fmt = np.lib.format
    version = fmt.read_magic(fh)
    if version == (1, 0):
        shape, _fortran, dtype = fmt.read_array_header_1_0(fh)
    elif version == (2, 0):
        shape, _fortran, dtype = fmt.read_array_header_2_0(fh)
    else:
        raise ValueError(f"unsupported .npy version {version}")
    return tuple(int(n) for n in shape), np.dtype(dtype)
