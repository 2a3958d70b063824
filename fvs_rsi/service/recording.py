"""The MCAP recording's file (``--record FILE.mcap``): opened, and checked, before the robot is
served; a write that fails mid-run (the disk filled, a file-size limit) ends the recording, never
the serving.

The Foxglove SDK's MCAP writer is handed this file object, not a path: its own path writer
reports a failed write only when the file is closed, by which time a run would have gone on
unrecorded without a word. Here the first failing write is caught and kept (``failure``), the
pump sees it at its next turn, says so once and drops the recording.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import foxglove
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

__all__ = ["McapFile", "open_mcap_recording"]

# Chunks of 256 kB (about five depth images): each is compressed in one go between two
# packets (lz4: ~0.1 ms), and at most that much is lost if the process dies.
_CHUNK_BYTES = 256 * 1024


class McapFile(io.RawIOBase):
    """A binary file that remembers its first failed write instead of raising it again."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path
        self._file = path.open("wb")
        self.failure: str | None = None

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def write(self, data: bytes | bytearray) -> int:  # type: ignore[override]
        if self.failure is not None:
            raise OSError(self.failure)
        try:
            return self._file.write(data)
        except OSError as exc:
            self.failure = f"{self.path}: {exc.strerror or exc}"
            raise

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        return self._file.seek(offset, whence)

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:
        if self.failure is None and not self._file.closed:
            try:
                self._file.flush()
            except OSError as exc:
                self.failure = f"{self.path}: {exc.strerror or exc}"

    def close(self) -> None:
        try:
            self._file.close()
        except OSError as exc:
            self.failure = self.failure or f"{self.path}: {exc.strerror or exc}"
        super().close()


def open_mcap_recording(
    path: Path, context: foxglove.Context
) -> tuple[McapFile, foxglove.mcap.MCAPWriter]:
    """Create ``path`` (replacing a file there) and start an MCAP writer on ``context``'s
    channels. OSError or ValueError, one line naming the file, if it cannot be written."""
    if path.suffix.lower() != ".mcap":
        raise ValueError(f"{path}: an MCAP recording's name ends in .mcap")
    if path.is_dir():
        raise ValueError(f"{path}: is a folder")
    try:
        file = McapFile(path)
    except OSError as exc:
        raise OSError(f"cannot record to {path}: {exc.strerror or exc}") from None
    options = MCAPWriteOptions(
        compression=MCAPCompression.Lz4,
        chunk_size=_CHUNK_BYTES,
        compression_threads=0,  # no compressor threads (they would inherit SCHED_FIFO)
    )
    return file, foxglove.open_mcap(file, context=context, writer_options=options)
