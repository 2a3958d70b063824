"""Latest-value handoff between the service process and the vision worker, in shared memory.

Two one-writer channels in one block of multiprocessing shared memory (a RawArray, handed to the
spawned worker at start):

- observations, worker -> service: one slot holding the newest HoleObservation;
- TCP poses, service -> worker: a ring of the last RING_SLOTS (time, T_base_tcp) samples, so the
  worker can look up the pose at a frame's capture time.

Each slot is a seqlock: the writer bumps the slot's counter to odd, writes the record, bumps it to
even; a reader copies the record between two reads of the counter and takes it only if the
counter was even and unchanged. A CRC-32 over the record is checked as well: CPython gives no
memory-ordering guarantee between the counter and the record, so on a weakly ordered CPU a torn
copy could otherwise pass. Nothing here blocks or waits: a reader that meets a write in progress
returns None and tries again next time. Reading one slot costs a few microseconds.
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing as mp
import struct
import zlib

import numpy as np

from fvs_rsi.vision.detector import REASONS
from fvs_rsi.vision.observation import HoleObservation

RING_SLOTS = 64  # 256 ms of TCP poses at one per 4 ms cycle

_LOCK = struct.Struct("<Q")
# observation: seq, capture time, found, reason index (-1: none), the pose's top 3x4 block (R | t)
# row-major, radius (NaN: none), quality; then its CRC-32
_OBS = struct.Struct("<QdBb6x12ddd")
# TCP pose: time, top 3x4 block (R | t) row-major
_POSE = struct.Struct("<d12d")
_CRC = struct.Struct("<I4x")
# status: heartbeat count, heartbeat time, last error (UTF-8, NUL padded)
_STATUS = struct.Struct("<Qd240s")

_OBS_SLOT = _LOCK.size + _OBS.size + _CRC.size
_POSE_SLOT = _LOCK.size + _POSE.size + _CRC.size
_OBS_AT = 0
_RING_COUNT_AT = _OBS_AT + _OBS_SLOT
_RING_AT = _RING_COUNT_AT + _LOCK.size
_STATUS_AT = _RING_AT + RING_SLOTS * _POSE_SLOT
_SIZE = _STATUS_AT + _STATUS.size


_NAN_POSE = np.full((4, 4), math.nan)


def _pack_pose(t: np.ndarray) -> list[float]:
    """The top 3x4 block (R | t), row-major: one numpy call."""
    return t[:3].ravel().tolist()


def _unpack_pose(values: tuple[float, ...] | list[float]) -> np.ndarray:
    t = np.eye(4)
    t[:3] = np.reshape(values, (3, 4))
    return t


class _Seqlock:
    """One seqlocked record at ``at`` in ``buf`` (layout: counter, record, CRC)."""

    __slots__ = ("_at", "_buf", "_crc_at", "_rec", "_rec_at")

    def __init__(self, buf: memoryview, at: int, record: struct.Struct) -> None:
        self._buf, self._at, self._rec = buf, at, record
        self._rec_at = at + _LOCK.size
        self._crc_at = self._rec_at + record.size

    def write(self, *values: object) -> None:
        buf = self._buf
        (count,) = _LOCK.unpack_from(buf, self._at)
        _LOCK.pack_into(buf, self._at, count + 1)
        self._rec.pack_into(buf, self._rec_at, *values)
        crc = zlib.crc32(buf[self._rec_at : self._crc_at])
        _CRC.pack_into(buf, self._crc_at, crc)
        _LOCK.pack_into(buf, self._at, count + 2)

    def read(self) -> tuple | None:
        buf = self._buf
        (before,) = _LOCK.unpack_from(buf, self._at)
        if before & 1:
            return None
        raw = bytes(buf[self._rec_at : self._crc_at + _CRC.size])
        (after,) = _LOCK.unpack_from(buf, self._at)
        if after != before or before == 0:
            return None
        n = self._rec.size
        (crc,) = _CRC.unpack_from(raw, n)
        if zlib.crc32(raw[:n]) != crc:
            return None
        return self._rec.unpack_from(raw)


class Handoff:
    """The shared block and both channels; one instance per process, around the same memory."""

    def __init__(self, shared: ctypes.Array[ctypes.c_ubyte] | None = None) -> None:
        self.shared = shared if shared is not None else mp.get_context("spawn").RawArray("B", _SIZE)
        if len(self.shared) != _SIZE:
            raise ValueError("shared block has the wrong size for this handoff")
        self._buf = memoryview(self.shared).cast("B")
        self._obs = _Seqlock(self._buf, _OBS_AT, _OBS)
        self._ring = [
            _Seqlock(self._buf, _RING_AT + i * _POSE_SLOT, _POSE) for i in range(RING_SLOTS)
        ]

    @staticmethod
    def size() -> int:
        return _SIZE

    def __getstate__(self) -> dict:
        return {"shared": self.shared}

    def __setstate__(self, state: dict) -> None:
        Handoff.__init__(self, state["shared"])

    # -- observations (worker writes, service reads) ----------------------------------------------
    def publish_observation(self, obs: HoleObservation) -> None:
        t = obs.t_cam_hole if obs.t_cam_hole is not None else _NAN_POSE
        reason = REASONS.index(obs.reason) if obs.reason is not None else -1
        radius = obs.radius_m if obs.radius_m is not None else math.nan
        self._obs.write(
            obs.seq, obs.capture_time_s, obs.found, reason, *_pack_pose(t), radius, obs.quality
        )

    def latest_observation(self) -> HoleObservation | None:
        rec = self._obs.read()
        if rec is None:
            return None
        seq, capture, found, reason, *pose, radius, quality = rec
        return HoleObservation(
            seq=seq,
            capture_time_s=capture,
            found=bool(found),
            reason=REASONS[reason] if reason >= 0 else None,
            t_cam_hole=_unpack_pose(pose) if found else None,
            radius_m=radius if found else None,
            quality=quality,
        )

    def observation_version(self) -> int:
        """The observation slot's write counter: unchanged means nothing new (one read)."""
        return _LOCK.unpack_from(self._buf, _OBS_AT)[0]

    def last_observation_seq(self) -> int:
        rec = self._obs.read()
        return int(rec[0]) if rec is not None else 0

    # -- TCP poses (service writes, worker reads) -------------------------------------------------
    def publish_tcp_pose(self, time_s: float, t_base_tcp: np.ndarray) -> None:
        (count,) = _LOCK.unpack_from(self._buf, _RING_COUNT_AT)
        self._ring[count % RING_SLOTS].write(time_s, *_pack_pose(t_base_tcp))
        _LOCK.pack_into(self._buf, _RING_COUNT_AT, count + 1)

    def tcp_poses(self) -> list[tuple[float, np.ndarray]]:
        """The ring's readable samples, oldest first."""
        (count,) = _LOCK.unpack_from(self._buf, _RING_COUNT_AT)
        out = []
        for k in range(max(0, count - RING_SLOTS), count):
            rec = self._ring[k % RING_SLOTS].read()
            if rec is not None:
                out.append((rec[0], _unpack_pose(rec[1:])))
        out.sort(key=lambda sample: sample[0])
        return out

    def latest_tcp_pose(self) -> tuple[float, np.ndarray] | None:
        (count,) = _LOCK.unpack_from(self._buf, _RING_COUNT_AT)
        if count == 0:
            return None
        rec = self._ring[(count - 1) % RING_SLOTS].read()
        return (rec[0], _unpack_pose(rec[1:])) if rec is not None else None

    # -- worker status ----------------------------------------------------------------------------
    def beat(self, time_s: float, error: str = "") -> None:
        (count,) = _LOCK.unpack_from(self._buf, _STATUS_AT)
        _STATUS.pack_into(
            self._buf, _STATUS_AT, count + 1, time_s, error.encode("utf-8", "replace")[:240]
        )

    def status(self) -> tuple[int, float, str]:
        """Heartbeat count, time of the last beat, last error text ('' if none)."""
        count, time_s, raw = _STATUS.unpack_from(self._buf, _STATUS_AT)
        return count, time_s, raw.rstrip(b"\0").decode("utf-8", "replace")
