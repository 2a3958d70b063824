"""structlog set-up: the fast path from structlog's performance guide.

No stdlib logging underneath, a filtering bound logger (calls below the level cost one method
lookup), orjson for JSON lines written as bytes. The hot loop never logs: it counts, and a
summary line a second reports.
"""

from __future__ import annotations

import logging
import sys
from typing import Literal

import orjson
import structlog

LogFormat = Literal["json", "console"]


def configure_logging(fmt: LogFormat = "json", level: str = "info") -> None:
    level_no = logging.getLevelNamesMapping()[level.upper()]
    processors: list[structlog.typing.Processor] = [
        structlog.contextvars.merge_contextvars,
        structlog.processors.add_log_level,
        structlog.processors.TimeStamper(fmt="iso", utc=True),
    ]
    if fmt == "json":
        processors.append(structlog.processors.JSONRenderer(serializer=orjson.dumps))
        # _Stdout has the write/flush the factories call, not all of BinaryIO/TextIO.
        factory: structlog.typing.WrappedLogger = structlog.BytesLoggerFactory(
            _Stdout(True)  # type: ignore[arg-type]
        )
    else:
        processors.append(structlog.dev.ConsoleRenderer(colors=sys.stdout.isatty()))
        factory = structlog.PrintLoggerFactory(_Stdout(False))  # type: ignore[arg-type]
    structlog.configure(
        cache_logger_on_first_use=True,
        wrapper_class=structlog.make_filtering_bound_logger(level_no),
        processors=processors,
        logger_factory=factory,
    )


class _Stdout:
    """sys.stdout as it is at each write, not as it was when logging was configured: a caller
    that swapped stdout for a while (a test capturing it) may have closed that stream since,
    and every logger bound to it would then fail on its first line."""

    def __init__(self, binary: bool) -> None:
        self._binary = binary

    def write(self, data: bytes | str) -> int:
        stream = sys.stdout.buffer if self._binary else sys.stdout
        return stream.write(data)  # type: ignore[arg-type]

    def flush(self) -> None:
        sys.stdout.flush()


def get_logger(name: str) -> structlog.typing.FilteringBoundLogger:
    return structlog.get_logger(name)
