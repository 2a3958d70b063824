"""An MCAP recording (``--record FILE.mcap``, ``fvs-rsi demo``) read back with the ``mcap``
reader: what channels it holds, the transforms and servo values over time, and the run as a
Trajectory for the paper-style plots (``fvs-rsi plot``), so a run on the real cell can be
plotted afterwards like a simulated one.

The hole the plots measure against is the simulation's true hole (base→hole_true) when the
recording has it, else the fused estimate (base→hole_fused): on the real cell, the service's
belief is all there is.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Schema
from mcap_protobuf.decoder import DecoderFactory

from fvs_rsi.analysis.trajectory_io import Trajectory, camera_steps
from fvs_rsi.pose import invert, make_transform
from fvs_rsi.quaternion import quaternion_to_matrix

__all__ = ["ChannelInfo", "Recording", "read_recording", "trajectory_from_recording"]


@dataclass(frozen=True)
class ChannelInfo:
    schema: str
    encoding: str
    log_times_ns: list[int]


@dataclass
class Recording:
    channels: dict[str, ChannelInfo] = field(default_factory=dict)
    # per /tf message: its log time and {child frame: (parent frame, T_parent_child 4x4 in m,
    # the transform's own timestamp ns: a camera frame's capture time for hole_measured)}
    tf: list[tuple[int, dict[str, tuple[str, np.ndarray, int]]]] = field(default_factory=list)
    servo: dict[int, dict[str, Any]] = field(default_factory=dict)  # log time ns → values
    rsi: list[tuple[int, dict[str, Any]]] = field(default_factory=list)


def read_recording(path: Path, topics: Iterable[str] = ("/tf", "/servo", "/rsi")) -> Recording:
    """Every channel's schema and message times; ``topics`` of /tf /servo /rsi decoded.
    ValueError naming the file if it is not a readable MCAP recording."""
    wanted = set(topics)
    rec = Recording()
    times: dict[str, list[int]] = {}
    kinds: dict[str, tuple[str, str]] = {}
    protobuf = DecoderFactory()
    decoders: dict[int, Callable[[bytes], Any]] = {}
    try:
        with path.open("rb") as fh:
            for schema, channel, message in make_reader(fh).iter_messages(log_time_order=False):
                times.setdefault(channel.topic, []).append(message.log_time)
                kinds[channel.topic] = (schema.name if schema else "", channel.message_encoding)
                if channel.topic not in wanted:
                    continue  # the images are not decoded
                decode = decoders.get(channel.id)
                if decode is None:
                    decode = decoders[channel.id] = _decoder(protobuf, channel, schema)
                _take(rec, channel.topic, message.log_time, decode(message.data))
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror or exc}") from None
    except (McapError, ValueError, KeyError, EOFError) as exc:
        raise ValueError(f"{path}: not a readable MCAP recording ({exc})") from None
    for topic, (schema_name, encoding) in kinds.items():
        rec.channels[topic] = ChannelInfo(schema_name, encoding, times[topic])
    return rec


def _decoder(protobuf: DecoderFactory, channel: Channel, schema: Schema | None) -> Any:
    if channel.message_encoding == "json":
        return json.loads
    decode = protobuf.decoder_for(channel.message_encoding, schema)
    if decode is None:
        raise ValueError(f"{channel.topic}: cannot decode {channel.message_encoding} messages")
    return decode


def _take(rec: Recording, topic: str, t_ns: int, decoded: Any) -> None:
    if topic == "/tf":
        frames = {}
        for tf in decoded.transforms:
            q, p = tf.rotation, tf.translation
            t = make_transform(quaternion_to_matrix(q.x, q.y, q.z, q.w), (p.x, p.y, p.z))
            stamp_ns = tf.timestamp.seconds * 1_000_000_000 + tf.timestamp.nanos
            frames[tf.child_frame_id] = (tf.parent_frame_id, t, stamp_ns)
        rec.tf.append((t_ns, frames))
    elif topic == "/servo":
        rec.servo[t_ns] = decoded
    elif topic == "/rsi":
        rec.rsi.append((t_ns, decoded))


def trajectory_from_recording(rec: Recording, t_des: np.ndarray) -> Trajectory:
    """The run from the first cycle the servo tracked (as ``fvs-rsi demo`` judges it), one row
    per /tf message: T_cam_hole = (T_base_tcp · T_tcp_camera)⁻¹ · T_base_hole, e from /servo."""
    times, poses, errors = [], [], []
    tracking = False
    for t_ns, frames in rec.tf:
        servo = rec.servo.get(t_ns)
        tracking = tracking or (servo is not None and servo.get("state") == "tracking")
        hole = frames.get("hole_true") or frames.get("hole_fused")
        if not tracking or hole is None or "tcp" not in frames or "camera" not in frames:
            continue
        t_base_cam = frames["tcp"][1] @ frames["camera"][1]
        poses.append(invert(t_base_cam) @ hole[1])
        times.append(t_ns * 1e-9)
        e = [servo.get(f"e{k}_mm") if servo else None for k in range(1, 6)]
        errors.append([np.nan if v is None else v * 1e-3 for v in e])
    if not poses:
        raise ValueError("the recording has no tracked cycle with the hole's pose to plot")
    t = np.asarray(times) - times[0]
    return Trajectory.from_poses(t, poses, errors, camera_steps(poses), t_des)
