"""The service's configuration: one TOML file plus FVS_… environment overrides.

Units in the file: lengths in metres, angles in degrees, times in seconds (the RSI wire uses mm
and degrees; the conversion happens where the wire is written). Every model forbids unknown
keys, so a misspelt key under any table is an error, not a silently ignored line.

Sources, highest priority first: explicit overrides passed by the CLI, environment variables
(``FVS_RSI__PORT=49153``: prefix FVS_, nested delimiter ``__``), the TOML file (``--config FILE``
or ``FVS_CONFIG``), the defaults below.
"""

from __future__ import annotations

import ipaddress
import json
import math
import os
import re
import tomllib
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_settings import (
    BaseSettings,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
    TomlConfigSettingsSource,
)

from fvs_rsi.errors import FvsRsiError
from fvs_rsi.files import MAX_TEXT_BYTES, FileRefused, read_bounded
from fvs_rsi.pose import pose_to_matrix
from fvs_rsi.robot_address import format_robot, parse_robot

_XML_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")

PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


def _bounds(unit: str, lo: float, hi: float, *, above: bool = False) -> Any:
    """A finite value in [lo, hi] (``above``: in (lo, hi]), its unit named in the message.
    Plausibility, not taste: a bound keeps a mistyped 1e300 or 1e-300 out of the servo."""
    return Field(
        gt=lo if above else None,
        ge=None if above else lo,
        le=hi,
        allow_inf_nan=False,
        json_schema_extra={"unit": unit},
    )


# The D435's usable depth range (its minimum distance at 848x480 is about 0.1 m, and beyond 3 m
# its depth error passes 2 % of the distance): a target outside it can never be observed.
CAMERA_RANGE_M = (0.1, 3.0)
# RSI's POSCORR blueprint bounds only the sign of its limits (LowerLim <= 0 <= UpperLim); a
# camera-guided correction larger than this is a typo, not an approach (a KR 120 R2700 reaches
# 2.7 m in all).
POSCORR_MAX_M = 2.0


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PoseConfig(_Model):
    """A KUKA-style frame: x y z in metres, a b c in degrees (R = Rz(a)·Ry(b)·Rx(c))."""

    x: Annotated[float, _bounds("m", -10.0, 10.0)] = 0.0
    y: Annotated[float, _bounds("m", -10.0, 10.0)] = 0.0
    z: Annotated[float, _bounds("m", -10.0, 10.0)] = 0.0
    a: Annotated[float, _bounds("deg", -360.0, 360.0)] = 0.0
    b: Annotated[float, _bounds("deg", -360.0, 360.0)] = 0.0
    c: Annotated[float, _bounds("deg", -360.0, 360.0)] = 0.0

    def matrix(self) -> np.ndarray:
        """The frame as a 4x4 homogeneous transform (metres)."""
        return pose_to_matrix(self.x, self.y, self.z, self.a, self.b, self.c)


class MountConfig(PoseConfig):
    """The camera on the tool: a bracket more than 1 m from the TCP is a typo (mm for m)."""

    x: Annotated[float, _bounds("m", -1.0, 1.0)] = 0.0
    y: Annotated[float, _bounds("m", -1.0, 1.0)] = 0.0
    z: Annotated[float, _bounds("m", -1.0, 1.0)] = 0.0


PoscorrLim = Annotated[float, _bounds("m", -POSCORR_MAX_M, POSCORR_MAX_M)]


class PoscorrLimits(_Model):
    """The robot-side POSCORR limits on the *accumulated* correction, mirrored here so the
    service stops cleanly (Stop = 1) before the robot would clamp or fault."""

    lower_m: tuple[PoscorrLim, PoscorrLim, PoscorrLim] = (-0.5, -0.5, -0.5)
    upper_m: tuple[PoscorrLim, PoscorrLim, PoscorrLim] = (0.5, 0.5, 0.5)
    max_rot_deg: Annotated[float, _bounds("deg", 0.0, 180.0, above=True)] = 45.0

    @model_validator(mode="after")
    def _ordered(self) -> PoscorrLimits:
        for axis, lo, hi in zip("xyz", self.lower_m, self.upper_m, strict=True):
            if not lo < 0.0 < hi:
                raise ValueError(f"need lower_m < 0 < upper_m on {axis} (got {lo}, {hi})")
        return self


ANY_ROBOT = "*"  # allowed_robots = ["*"]: answer any sender (an empty list refuses a real host)


class RsiConfig(_Model):
    host: str = "0.0.0.0"
    port: Annotated[int, Field(ge=0, le=65535)] = 49152  # 0 = any free port (tests, demo)
    allowed_robots: list[str] = Field(default_factory=list)
    sentype: str = "ImFree"
    correction_frame: Literal["base", "tool"] = "base"
    extra_answer: dict[str, str] = Field(default_factory=dict)
    max_datagram: Annotated[int, Field(ge=256, le=65507)] = 8192
    realtime_priority: Annotated[int, Field(ge=0, le=99)] = 0
    cpu_affinity: list[Annotated[int, Field(ge=0)]] = Field(default_factory=list)
    poscorr: PoscorrLimits = PoscorrLimits()
    # The robot program sets $TOOL = TOOL_DATA[tool_number] and $BASE = BASE_DATA[base_number]
    # before RSI starts: RIst, RefCorrSys and [camera.mount] all mean these two frames.
    tool_number: Annotated[int, Field(ge=1, le=16)] = 1
    base_number: Annotated[int, Field(ge=1, le=32)] = 1
    # Before RSI_ON the program waits for $IN[sensor_ready_input] (the sensor PC sets it when
    # serve answers); 0: no such input wired, the program HALTs and asks the operator instead.
    sensor_ready_input: Annotated[int, Field(ge=0, le=8192)] = 0
    # ETHERNET object Timeout: late answers before RSI stops with KSS29002 RSITimeout.
    ethernet_timeout_packets: Annotated[int, Field(ge=1, le=1000)] = 100
    # Keep-warm (service/keep_warm.py): keep_warm_lead_us before the next packet is due the
    # service rehearses the answer path on a shadow core, then busy-polls the socket for the
    # packet until keep_warm_spin_cap_us after that (µs, at most one 4 ms cycle). It pays only
    # where the spin cannot be preempted: at SCHED_FIFO, 500 / 1500 took 60-100 µs off the
    # answer for a quarter of one core; at the default scheduler its tail was worse
    # (docs/service.md). So "auto" (the default) turns it on only when realtime_priority was
    # granted and the service has 2 or more CPUs; "on" and "off" decide regardless.
    keep_warm: Literal["auto", "on", "off"] = "auto"
    keep_warm_lead_us: Annotated[int, Field(ge=1, le=4000)] = 500
    keep_warm_spin_cap_us: Annotated[int, Field(ge=1, le=4000)] = 1500

    @field_validator("keep_warm_lead_us", "keep_warm_spin_cap_us", mode="before")
    @classmethod
    def _zero_is_not_off(cls, v: object) -> object:
        if v == 0 and not isinstance(v, bool):  # what "off" was written as before keep_warm
            raise ValueError('0 µs does not turn keep-warm off: set keep_warm = "off"')
        return v

    @model_validator(mode="after")
    def _spin_covers_lead(self) -> RsiConfig:
        lead, cap = self.keep_warm_lead_us, self.keep_warm_spin_cap_us
        if cap < lead:
            raise ValueError(
                f"keep_warm_spin_cap_us ({cap}) must be at least keep_warm_lead_us ({lead}): "
                "the spin starts that long before the packet is due"
            )
        return self

    @field_validator("host")
    @classmethod
    def _host_is_ip(cls, v: str) -> str:
        ipaddress.ip_address(v)
        return v

    @field_validator("allowed_robots")
    @classmethod
    def _robots_are_ips(cls, v: list[str]) -> list[str]:
        if ANY_ROBOT in v:  # the explicit "answer every sender"; never mixed with addresses
            if len(v) != 1:
                raise ValueError(f'"{ANY_ROBOT}" (any robot) must be the only entry')
            return v
        # "ip" (any port) or "ip:port" / "[v6]:port" (that source only); see service.binding
        return [format_robot(*parse_robot(item)) for item in v]

    @field_validator("sentype")
    @classmethod
    def _sentype_is_name(cls, v: str) -> str:
        if not _XML_NAME.match(v):
            raise ValueError("must be a plain XML attribute value like ImFree")
        return v

    @field_validator("extra_answer")
    @classmethod
    def _extra_are_elements(cls, v: dict[str, str]) -> dict[str, str]:
        reserved = {"RKorr", "IPOC", "EStr", "Stop"}
        for tag, text in v.items():
            if not _XML_NAME.match(tag) or tag in reserved:
                raise ValueError(f"{tag!r} is not an allowed element name")
            if any(ch in text for ch in "<>&\"'") or not text.isascii():
                raise ValueError(f"text of {tag!r} must be plain ASCII without markup")
        return v


class ControlConfig(_Model):
    cycle_s: Annotated[float, _bounds("s", 1e-4, 0.1)] = 0.004
    v_max: Annotated[float, _bounds("m/s", 1e-4, 2.0)] = 0.05
    w_max: Annotated[float, _bounds("deg/s", 0.01, 360.0)] = 40.0
    beta_p: Annotated[float, _bounds("(gain)", 1e-6, 1.0)] = 0.001
    beta_r: Annotated[float, _bounds("(gain)", 1e-6, 1.0)] = 0.001
    limiter: Literal["paper", "coupled"] = "paper"
    axis_length: Annotated[float, _bounds("m", 0.01, 2.0)] = 0.1
    a_max: Annotated[float, _bounds("m/s²", 1e-3, 50.0)] | None = None
    alpha_max: Annotated[float, _bounds("deg/s²", 0.01, 36000.0)] | None = None


class TargetConfig(_Model):
    """The desired hole pose in the camera frame (T_des): x y z in m, b c in deg."""

    x: Annotated[float, _bounds("m", -CAMERA_RANGE_M[1], CAMERA_RANGE_M[1])] = 0.0
    y: Annotated[float, _bounds("m", -CAMERA_RANGE_M[1], CAMERA_RANGE_M[1])] = 0.15
    z: Annotated[float, _bounds("m (the camera's depth range)", *CAMERA_RANGE_M)] = 0.6
    b: Annotated[float, Field(ge=-89.0, le=89.0)] = 0.0
    c: Annotated[float, Field(ge=-89.0, le=89.0)] = 0.0


class CameraConfig(_Model):
    mount: MountConfig = MountConfig()


WallSide = Annotated[float, _bounds("m", 0.05, 20.0)]


ShareFloat = Annotated[float, _bounds("(a share)", 0.0, 1.0)]


class SyntheticVisionConfig(_Model):
    # The hole frame in robot BASE. Default: a wall 2.4 m in front of the robot (hole axis = base
    # +X, into the wall; its x axis = base -Z, the reference direction), 1.1 m up.
    hole: PoseConfig = PoseConfig(x=2.4, y=0.0, z=1.1, a=0.0, b=90.0, c=0.0)
    hole_radius: Annotated[float, Field(gt=0.001, le=0.5)] = 0.02
    noise: bool = True
    seed: int = 0
    # The wall around the hole (width, height in m, centred on it) and the back wall seen through
    # the hole, in m behind the wall's front surface (None: nothing behind, no depth there).
    wall_size_m: tuple[WallSide, WallSide] = (2.0, 2.0)
    back_wall_m: Annotated[float, Field(gt=0.02, le=10.0)] | None = 0.5
    back_wall_tilt_deg: Annotated[float, _bounds("deg", -60.0, 60.0)] = 0.0
    # D435 artifacts (with noise = true; sim/d435.py DepthArtifacts), realistic by default (issue
    # #11, = sim.d435.REALISTIC): what a D435 shows at depth edges and at close range.
    flying_pixel_share: tuple[ShareFloat, ShareFloat] = (0.1, 0.5)  # of the edge band, per frame
    flying_band_px: Annotated[int, Field(ge=1, le=5, json_schema_extra={"unit": "px"})] = 2
    flying_beyond_m: Annotated[float, _bounds("m", 0.0, 0.2)] = 0.03
    rim_dropout_max: ShareFloat = 0.25  # share of the rim without depth, up to, per frame
    invalid_patches_per_frame: Annotated[float, _bounds("per frame", 0.0, 50.0)] = 1.0
    close_speckle_max: ShareFloat = 0.15  # share of pixels dropped at the minimum range
    # σ_d of the stereo matching, in px of disparity: σ_z = z²·σ_d/(f·B), 0.08 px on a D435
    subpixel_rms_px: Annotated[float, _bounds("px", 0.0, 1.0)] = 0.08
    # The right imager's blind side: the band at the image's left edge and the shadow left of
    # every foreground edge (inside a hole's image-right rim) have no depth.
    stereo_occlusion: bool = True
    # The mixed pixels beside that shadow span the wall to the surface the shadow falls on, as at
    # any depth edge (false: they reach only the wall, the one-sided camera before issue 11's
    # sixth wave, which hid a camera-x bias of the rim fit).
    mixed_across_shadow: bool = True
    # share of an invalid patch's kept border pixels with a disparity error of ±(0.5-3) px
    patch_edge_outlier_share: ShareFloat = 0.25

    @model_validator(mode="after")
    def _share_ordered(self) -> SyntheticVisionConfig:
        if self.flying_pixel_share[0] > self.flying_pixel_share[1]:
            raise ValueError("flying_pixel_share must be [low, high] with low <= high")
        return self

    # The camera's TRUE pose in the TCP frame, the one the synthetic camera renders from; None:
    # where [camera.mount] (what the service believes) says. Different: a calibration error.
    mount: MountConfig | None = None


class VisionConfig(_Model):
    # The live camera by default: a simulated one would drive a real robot toward a hole that
    # is not there. synthetic/playback answer only loopback robots unless the next key says so.
    source: Literal["realsense", "playback", "synthetic"] = "realsense"
    simulated_camera_with_real_robot: bool = False
    serial: Annotated[str, Field(pattern=r"^[0-9A-Za-z]*$", max_length=32)] = ""  # "" = any
    fusion: Literal["base", "camera"] = "base"
    max_age_s: Annotated[float, _bounds("s", 0.001, 5.0)] = 0.2
    fps: Literal[6, 15, 30, 60, 90] = 30
    width: Annotated[int, Field(ge=64, le=1280)] = 848
    height: Annotated[int, Field(ge=48, le=720)] = 480
    playback_file: Path | None = None
    playback_real_time: bool = True  # False: as fast as the worker reads
    # librealsense post-processing before the detector (live camera); no hole filling, on purpose
    filters: tuple[Literal["decimation", "spatial", "temporal"], ...] = ()
    min_quality: Annotated[float, Field(ge=0.0, le=1.0)] = 0.5
    # The hole looked for: rims of radius expected·(1 ± tolerance) are candidates, others (other
    # holes, round things) are not.
    expected_radius_m: Annotated[float, _bounds("m", 0.002, 0.5, above=True)] = 0.02
    radius_tolerance: Annotated[float, _bounds("(relative)", 0.0, 0.99, above=True)] = 0.3
    max_jump_m: Annotated[float, _bounds("m", 1e-4, 0.5)] = 0.02
    max_jump_deg: Annotated[float, _bounds("deg", 0.01, 90.0)] = 3.0
    # fusion = "base": the hole estimate is a running mean over this many accepted frames (the
    # hole does not move in BASE; the noise falls, control/fusion.py); 1 = the newest frame only.
    # 3: a real 3 mm shift while inserting still aborts in time (5 did not, with 2 mm allowed).
    average_frames: Annotated[int, Field(ge=1, le=100)] = 3
    # The camera worker's CPU priority below the service's (realtime.background_priority) and
    # its session: "own" makes it a program of its own to the kernel's autogroup scheduler, so a
    # host load leaves it a share of its core; "service" keeps it in the service's session. The
    # default keeps it below the service whatever the scheduler: on a quiet machine at the
    # default scheduler (no SCHED_FIFO: a container without CAP_SYS_NICE) "other" at nice 10 in
    # its own session took the service's answer p99 from 0.5 to 3.0 ms (a worker of its own
    # session competes with the service as an equal). A loaded cell PC where vision starves runs
    # "other", 10, "own" with SCHED_FIFO for the service. The figures:
    # benchmarks/bench_background.py, docs/service.md "The camera worker's CPU share".
    worker_policy: Literal["idle", "batch", "other"] = "idle"
    worker_nice: Annotated[int, Field(ge=0, le=19)] = 19
    worker_session: Literal["own", "service"] = "service"
    synthetic: SyntheticVisionConfig = SyntheticVisionConfig()

    @model_validator(mode="after")
    def _playback_has_file(self) -> VisionConfig:
        if self.source == "playback" and self.playback_file is None:
            raise ValueError("source = 'playback' needs playback_file")
        return self


class SafetyConfig(_Model):
    """How the supervisor brings the step down when it stops trusting the hole pose."""

    decel: Annotated[float, _bounds("m/s²", 1e-3, 20.0)] = 0.5  # translation ramp-down
    alpha_decel: Annotated[float, _bounds("deg/s²", 0.1, 3600.0)] = 400.0  # rotation ramp-down
    stop_cycles: Annotated[int, Field(ge=1, le=1000)] = 10
    # An RIst beyond these is implausible (a doubt: hold the last plausible pose, ramp down):
    # farther from the BASE origin than the robot reaches, or moved faster than it can.
    reach_m: Annotated[float, _bounds("m", 0.1, 20.0, above=True)] = 4.0
    robot_speed: Annotated[float, _bounds("m/s", 0.0, 10.0, above=True)] = 2.0  # fastest TCP
    robot_turn_rate: Annotated[float, _bounds("deg/s", 0.0, 3600.0, above=True)] = 360.0
    # A new hole (a confirmed jump of the estimate): this long at rest before approaching it.
    settle_s: Annotated[float, _bounds("s", 0.0, 5.0)] = 0.1


# [min, max, step]: every value min, min + step, ... up to max (inclusive).
_RangeValue = Annotated[float, _bounds("m or deg", -360.0, 360.0)]
RangeTriple = tuple[_RangeValue, _RangeValue, _RangeValue]


class ScanConfig(_Model):
    """``fvs-rsi scan``: the viewpoints around the hole (the paper's section III.B) and how each
    is judged. Defaults = the paper's example grid (4·4·3·3 = 144 viewpoints)."""

    d_m: RangeTriple = (0.3, 1.2, 0.3)  # m, camera distance from the hole along its axis
    l_m: RangeTriple = (0.0, 0.45, 0.15)  # m, camera offset along the hole's x axis
    theta_deg: RangeTriple = (-10.0, 10.0, 10.0)  # deg, camera rotation about its y axis
    phi_deg: RangeTriple = (-10.0, 10.0, 10.0)  # deg, camera rotation about its x axis
    frames: Annotated[int, Field(ge=1, le=1000)] = 10  # detection attempts per viewpoint
    min_success: Annotated[float, Field(gt=0.0, le=1.0)] = 0.9  # success rate to recommend
    # --through-rsi: the camera is at a viewpoint when the servo's |e| is below settle_m
    settle_m: Annotated[float, Field(gt=0.0, le=0.05)] = 0.002
    settle_timeout_s: Annotated[float, Field(gt=0.0, le=3600.0)] = 120.0

    @field_validator("d_m", "l_m", "theta_deg", "phi_deg")
    @classmethod
    def _range_is_a_grid(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        lo, hi, step = v
        if not step > 0.0:
            raise ValueError(f"step must be > 0 (got [{lo:g}, {hi:g}, {step:g}])")
        if lo > hi:
            raise ValueError(f"empty range: min {lo:g} > max {hi:g}")
        return v


class TelemetryConfig(_Model):
    """[telemetry]: the Foxglove live view and the MCAP recording (fvs_rsi/service/recording.py).
    Rates are in robot time; the packet path only appends to a buffer, whatever they are."""

    live: bool = False  # serve the Foxglove WebSocket view (fvs-rsi serve --live)
    live_host: str = "127.0.0.1"
    live_port: Annotated[int, Field(ge=0, le=65535)] = 8765  # 0 = any free port (tests)
    # /tf /hole /servo /rsi, and /depth /detection, in messages a second
    pose_rate_hz: Annotated[float, _bounds("Hz", 0.0, 250.0, above=True)] = 50.0
    image_rate_hz: Annotated[float, _bounds("Hz", 0.0, 30.0, above=True)] = 10.0

    @field_validator("live_host")
    @classmethod
    def _live_host_is_ip(cls, v: str) -> str:
        ipaddress.ip_address(v)
        return v


class ToolConfig(PoseConfig):
    """The tool tip frame in the camera frame (its z axis the insertion direction): a tool more
    than 1 m from the camera is a typo (mm for m)."""

    x: Annotated[float, _bounds("m", -1.0, 1.0)] = 0.0
    y: Annotated[float, _bounds("m", -1.0, 1.0)] = 0.15
    z: Annotated[float, _bounds("m", -1.0, 1.0)] = 0.0


# The D435's depth is usable from about 0.3 m (it reports none below MinZ, 0.17 m, and speckle
# is worst below 0.3 m); the alignment phase needs the hole in view with some depth to spare
# (the tool's lateral corrections move the camera a little along its axis).
INSERTION_MIN_VIEW_M = 0.35


class InsertionConfig(_Model):
    """[insertion] (issue #16): after alignment, insert the tool along the hole axis to a depth,
    hold, retract (fvs_rsi/control/insertion.py). Cross-checks with [control], [target] and
    [vision] are in Settings (they need those sections)."""

    enabled: bool = False
    tool: ToolConfig = ToolConfig()
    tool_radius_m: Annotated[float, _bounds("m", 0.0, 0.5, above=True)] = 0.008
    standoff_m: Annotated[float, _bounds("m", 0.0, CAMERA_RANGE_M[1], above=True)] = 0.6
    depth_m: Annotated[float, _bounds("m", 0.0, 1.0, above=True)] = 0.05
    speed_m_s: Annotated[float, _bounds("m/s", 0.0, 2.0, above=True)] = 0.02
    dwell_s: Annotated[float, _bounds("s", 0.0, 600.0)] = 1.0
    aligned_mm: Annotated[float, _bounds("mm", 0.0, 50.0, above=True)] = 0.5
    aligned_deg: Annotated[float, _bounds("deg", 0.0, 10.0, above=True)] = 0.2
    aligned_s: Annotated[float, _bounds("s", 0.0, 60.0)] = 0.5
    # The hole lock at the standoff (control/insertion_lock.py): the frames taken there are
    # averaged and the tool steered in on their mean once its standard error across the axis is
    # within lock_error_mm and its axis's within lock_error_deg, over at least lock_frames and up
    # to lock_max_frames (then the window slides), with no frame farther than lock_outlier_mm
    # across the axis (or aligned_deg in its axis) from the line through the others and no
    # drift. At least 5 frames: fewer scatter too unsurely to bound anything (a window of n
    # shows under a quarter of the true variance in 38 % of draws at n = 2, 9 % at 5, 1.3 % at
    # the default 10: χ² with n − 1 degrees of freedom).
    # lock_error_mm 0.15: the entry target is 1.0 mm; the camera's own bias at the
    # standoff (≤ 0.25 mm measured) and the blind travel's mount error (0.35 m · 0.075°,
    # 0.45 mm, a calibrate-good mount) leave 0.3 mm, the lock's 2σ (and its 3σ, 0.45 mm, inside
    # the 0.5 mm band). It is also what the previous lock's mean of 10 running-mean values knew
    # (0.16 mm at the D435's 0.57 mm a frame), so the entry is no worse, and the D435 needs
    # about 15 frames for it. lock_max_frames 40 (1.3 s at 30 fps): the noisiest camera that
    # still locks scatters 0.15 mm · √40 = 0.95 mm a frame. lock_error_deg 0.05: 0.15° at 3σ
    # over the 0.05 m depth moves the tip 0.13 mm (the D435's axis: 0.02° a frame).
    # lock_outlier_mm 2: the lateral abort's threshold (a frame that far off would abort the
    # insertion), the realistic D435's 99.9th percentile at the standoff. docs/insertion.md, "Lock".
    lock_frames: Annotated[int, Field(ge=5, le=1000)] = 10
    lock_max_frames: Annotated[int, Field(ge=5, le=1000)] = 40
    lock_error_mm: Annotated[float, _bounds("mm", 0.0, 10.0, above=True)] = 0.15
    lock_error_deg: Annotated[float, _bounds("deg", 0.0, 5.0, above=True)] = 0.05
    lock_outlier_mm: Annotated[float, _bounds("mm", 0.0, 100.0, above=True)] = 2.0
    max_lateral_mm: Annotated[float, _bounds("mm", 0.0, 100.0, above=True)] = 2.0
    max_axis_deg: Annotated[float, _bounds("deg", 0.0, 45.0, above=True)] = 0.5
    # How far the tip may travel without a fresh camera pose (None: standoff + depth, all of it).
    blind_max_m: Annotated[float, _bounds("m", 0.0, 5.0)] | None = None
    # The bounded waits (control/insertion.py): the approach into the aligned band, the lock
    # from first reaching the band, and a run of doubtful cycles that holds the tool in a moving
    # phase. Approach and lock: about 4x the longest that succeeded on the loaded 2-vCPU machine
    # (docs/insertion.md, "Bounded waits"); stall: a choice (no stall was seen in a run).
    approach_timeout_s: Annotated[float, _bounds("s", 0.0, 3600.0, above=True)] = 240.0
    lock_timeout_s: Annotated[float, _bounds("s", 0.0, 600.0, above=True)] = 120.0
    stall_timeout_s: Annotated[float, _bounds("s", 0.0, 600.0, above=True)] = 5.0

    @model_validator(mode="after")
    def _thresholds_ordered(self) -> InsertionConfig:
        if self.aligned_mm > self.max_lateral_mm:
            raise ValueError(
                f"aligned_mm ({self.aligned_mm:g} mm) must not exceed max_lateral_mm "
                f"({self.max_lateral_mm:g} mm): the insertion would abort as it starts"
            )
        if self.aligned_deg > self.max_axis_deg:
            raise ValueError(
                f"aligned_deg ({self.aligned_deg:g} deg) must not exceed max_axis_deg "
                f"({self.max_axis_deg:g} deg): the insertion would abort as it starts"
            )
        self._lock_ordered()
        if self.lock_timeout_s <= self.aligned_s:
            raise ValueError(
                f"lock_timeout_s ({self.lock_timeout_s:g} s) must exceed aligned_s "
                f"({self.aligned_s:g} s): the insertion would give up before it could start"
            )
        return self

    def _lock_ordered(self) -> None:
        if self.lock_max_frames < self.lock_frames:
            raise ValueError(
                f"lock_max_frames ({self.lock_max_frames}) must not be below lock_frames "
                f"({self.lock_frames}): the window could never hold enough frames"
            )
        # The lock's 3σ must fit in the band the tool was aligned in, or a locked hole could
        # lie outside the band the alignment was judged against.
        if 3.0 * self.lock_error_mm > self.aligned_mm + 1e-12:
            raise ValueError(
                f"lock_error_mm ({self.lock_error_mm:g} mm) must not exceed aligned_mm / 3 "
                f"({self.aligned_mm / 3.0:.3g} mm): the lock's 3σ must fit in the aligned band"
            )
        if 3.0 * self.lock_error_deg > self.aligned_deg + 1e-12:
            raise ValueError(
                f"lock_error_deg ({self.lock_error_deg:g} deg) must not exceed aligned_deg / 3 "
                f"({self.aligned_deg / 3.0:.3g} deg): the lock's 3σ must fit in the aligned band"
            )
        if self.lock_outlier_mm > self.max_lateral_mm:
            raise ValueError(
                f"lock_outlier_mm ({self.lock_outlier_mm:g} mm) must not exceed max_lateral_mm "
                f"({self.max_lateral_mm:g} mm): a frame that would abort the insertion must "
                "not be averaged into the lock"
            )
        # The noisiest window that can lock scatters by error·√max_frames; two holes seen in
        # turn scatter by up to half their distance: at most outlier / 2 keeps two holes more
        # than outlier apart (whose lone frames are dropped as outliers) from locking on their
        # midpoint.
        noisiest_mm = self.lock_error_mm * math.sqrt(self.lock_max_frames)
        if noisiest_mm > self.lock_outlier_mm / 2.0 + 1e-12:
            raise ValueError(
                f"lock_error_mm x sqrt(lock_max_frames) ({noisiest_mm:.3g} mm) must not exceed "
                f"lock_outlier_mm / 2 ({self.lock_outlier_mm / 2.0:g} mm): two holes "
                "lock_outlier_mm apart seen in turn could lock on their midpoint"
            )

    @property
    def blind_limit_m(self) -> float:
        return self.standoff_m + self.depth_m if self.blind_max_m is None else self.blind_max_m

    def tool_matrix(self) -> np.ndarray:
        """T_cam_tool: the tool tip frame in the camera frame (metres)."""
        return self.tool.matrix()

    def target(self) -> TargetConfig:
        """The [target] this task implies: the hole on the tool's axis, standoff_m ahead of the
        tip (the default tool and standoff give the paper's 0, 0.15, 0.6 m). A round hole has no
        angle about its axis, so a = 0 and b, c point D's axis along the tool's:
        Ry(b)·Rx(c)·z = (sin b cos c, −sin c, cos b cos c)."""
        t = self.tool_matrix()
        x, y, z = t[:3, 3] + self.standoff_m * t[:3, 2]
        zx, zy, zz = t[:3, 2]
        b = float(np.degrees(np.arctan2(zx, zz)))
        c = float(np.degrees(-np.arcsin(np.clip(zy, -1.0, 1.0)))) + 0.0  # no -0
        return TargetConfig(x=float(x), y=float(y), z=float(z), b=b, c=c)


def targets_agree(a: TargetConfig, b: TargetConfig) -> bool:
    lengths = (a.x - b.x, a.y - b.y, a.z - b.z)
    return max(map(abs, lengths)) <= 1e-6 and max(abs(a.b - b.b), abs(a.c - b.c)) <= 1e-4


class Settings(BaseSettings):
    model_config = SettingsConfigDict(
        env_prefix="FVS_",
        env_nested_delimiter="__",
        extra="forbid",
        frozen=True,
    )

    rsi: RsiConfig = RsiConfig()
    control: ControlConfig = ControlConfig()
    target: TargetConfig = TargetConfig()
    camera: CameraConfig = CameraConfig()
    vision: VisionConfig = VisionConfig()
    safety: SafetyConfig = SafetyConfig()
    scan: ScanConfig = ScanConfig()
    telemetry: TelemetryConfig = TelemetryConfig()
    insertion: InsertionConfig = InsertionConfig()

    @model_validator(mode="after")
    def _insertion_fits(self) -> Settings:
        """[insertion] against the other sections (issue #16); with it enabled, [target] is the
        one the tool and standoff imply (an explicit [target] must agree with it)."""
        ins = self.insertion
        if not ins.enabled:
            return self
        if ins.speed_m_s > self.control.v_max:
            raise ValueError(
                f"insertion.speed_m_s: {ins.speed_m_s:g} m/s is above [control] v_max "
                f"{self.control.v_max:g} m/s"
            )
        if ins.tool_radius_m >= self.vision.expected_radius_m:
            raise ValueError(
                f"insertion.tool_radius_m: {ins.tool_radius_m:g} m does not fit the hole "
                f"([vision] expected_radius_m {self.vision.expected_radius_m:g} m)"
            )
        clearance_mm = (self.vision.expected_radius_m - ins.tool_radius_m) * 1e3
        if ins.max_lateral_mm >= clearance_mm - 1e-9:  # 1e-9: the mm conversion's rounding
            # The lateral abort is the only guard against the rim while moving in: it must
            # fire before the tool's side reaches the hole's edge.
            raise ValueError(
                f"insertion.max_lateral_mm: {ins.max_lateral_mm:g} mm is not below the clearance "
                f"{clearance_mm:.3g} mm ([vision] expected_radius_m - tool_radius_m): the tool "
                "would touch the rim before the insertion aborted"
            )
        lock_s = ins.lock_frames / self.vision.fps
        if ins.lock_timeout_s <= lock_s:
            raise ValueError(
                f"insertion.lock_timeout_s: {ins.lock_timeout_s:g} s is too short for lock_frames "
                f"{ins.lock_frames} at [vision] fps {self.vision.fps:g} ({lock_s:.3g} s of frames)"
            )
        target = ins.target()
        if target.z < INSERTION_MIN_VIEW_M:
            raise ValueError(
                f"insertion.standoff_m: {ins.standoff_m:g} m puts the hole {target.z:.3f} m from "
                f"the camera when aligned, below its minimum range plus margin "
                f"({INSERTION_MIN_VIEW_M:g} m)"
            )
        if "target" in self.model_fields_set and not targets_agree(self.target, target):
            raise ValueError(
                "target: an explicit [target] disagrees with the one [insertion] tool and "
                f"standoff_m imply (x {target.x:g}, y {target.y:g}, z {target.z:g} m, "
                f"b {target.b:g}, c {target.c:g} deg): leave [target] out"
            )
        self.__dict__["target"] = target  # frozen: the derived target replaces the default
        return self

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        sources: list[PydanticBaseSettingsSource] = [init_settings, env_settings]
        toml_file = _toml_path_for_load
        if toml_file is not None:
            sources.append(TomlConfigSettingsSource(settings_cls, toml_file=toml_file))
        return tuple(sources)

    @classmethod
    def from_sections(cls, **sections: BaseModel) -> Settings:
        """These sections (``control=ControlConfig(...)``, ...), the others at their defaults,
        reading neither the environment nor a file: for a program that embeds the core.
        TypeError for a name that is no section or a value of the wrong type."""
        for name, value in sections.items():
            field = cls.model_fields.get(name)
            if field is None or type(value) is not field.annotation:
                raise TypeError(f"Settings has no section {name}={type(value).__name__}")
        values: dict[str, Any] = dict(sections)
        return cls.model_construct(**values)


# Set only for the duration of one load_settings() call: pydantic-settings picks its sources in
# a classmethod, so the file to read has to reach it from outside the instance.
_toml_path_for_load: Path | None = None


class ConfigError(FvsRsiError):
    """A config problem, already phrased as one line naming the file, the key and the problem."""


def load_settings(path: str | os.PathLike[str] | None = None, **overrides: Any) -> Settings:
    """Load the config: ``path``, else $FVS_CONFIG, else defaults only; env vars override it.

    Raises ConfigError with one readable line on any problem (the CLI turns it into exit 2).
    """
    global _toml_path_for_load
    if path is None and os.environ.get("FVS_CONFIG"):
        path = os.environ["FVS_CONFIG"]
    where = str(path) if path is not None else "(defaults and FVS_ environment)"
    if path is not None:
        file = Path(path)
        if not file.exists():
            raise ConfigError(_not_found(where))
        try:
            data = tomllib.loads(read_bounded(file, MAX_TEXT_BYTES).decode("utf-8"))
        except FileRefused as exc:
            raise ConfigError(f"config error: {exc}") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"config error: {where}: not valid TOML: {exc}") from None
        except UnicodeDecodeError as exc:  # tomllib decodes first; that error is not its own
            raise ConfigError(
                f"config error: {where}: not valid TOML: not UTF-8 text (byte {exc.start})"
            ) from None
        except OSError as exc:
            raise ConfigError(f"config error: {where}: cannot read: {exc.strerror}") from None
        _check_file_types(data, where)
        _toml_path_for_load = file
    try:
        return Settings(**overrides)
    except ValidationError as exc:
        raise ConfigError(f"config error: {where}: {_first_problem(exc)}") from None
    except ValueError as exc:  # e.g. an env var whose JSON cannot be decoded
        raise ConfigError(f"config error: {where}: {exc}") from None
    finally:
        _toml_path_for_load = None


def revalidated(data: dict[str, Any], where: str) -> Settings:
    """Settings from ``data`` (a dump of loaded settings, changed), every check run again, the
    environment not read; ConfigError (one line) on a problem."""
    try:
        return Settings.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"config error: {where}: {_first_problem(exc)}") from None


# The image sets FVS_CONTAINER=1 and FVS_CONFIG=/etc/fvs-rsi/config.toml and bakes no config in:
# the cell's own file has to be mounted there.
_CONTAINER_HINT = (
    "docker run --network host -v /path/to/cell.toml:/etc/fvs-rsi/config.toml:ro fvs-rsi serve"
)


def _not_found(where: str) -> str:
    message = f"config file {where} not found"
    if os.environ.get("FVS_CONTAINER") == "1":
        message += f"\nmount your cell's config: {_CONTAINER_HINT}"
    return message


# Pydantic's type errors: the value is of the wrong kind (strict mode reports these only).
_TYPE_ERRORS = frozenset({"int_type", "float_type", "bool_type", "string_type", "int_from_float"})


def _check_file_types(data: dict[str, Any], where: str) -> None:
    """TOML has types, so the file's values are taken strictly: ``port = true`` or
    ``v_max = "0.05"`` is a mistake, not a 1 or a 0.05 (an environment variable is always a
    string and still converts). Only type errors are reported here; every other problem is
    reported by the full load, where the environment may still complete a table."""
    for table, value in data.items():
        field = Settings.model_fields.get(table)
        if field is None:
            continue  # an unknown table: the full load names it
        try:
            _adapter(table).validate_json(json.dumps(value, default=str), strict=True)
        except ValidationError as exc:
            for err in exc.errors(include_url=False):
                if err["type"] in _TYPE_ERRORS:
                    key = ".".join(str(part) for part in (table, *err["loc"]))
                    raise ConfigError(
                        f"config error: {where}: {key}: {err['msg']} "
                        f"(got {err.get('input')!r:.40}); TOML values are not converted"
                    ) from None


def _adapter(table: str) -> TypeAdapter[Any]:
    if table not in _ADAPTERS:
        _ADAPTERS[table] = TypeAdapter(Settings.model_fields[table].annotation)
    return _ADAPTERS[table]


_ADAPTERS: dict[str, TypeAdapter[Any]] = {}


def _first_problem(exc: ValidationError) -> str:
    problems = []
    for err in exc.errors(include_url=False):
        if not err["loc"] and err["type"] == "value_error":  # a cross-section check
            problems.append(str(err["ctx"]["error"]))  # it names its key itself
            continue
        key = ".".join(str(part) for part in err["loc"]) or "(top level)"
        env_var = _env_source(err["loc"])
        if env_var is not None:  # the value came from the environment, not from the file
            key += f" (from {env_var})"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        elif not isinstance(err.get("input"), dict | list):
            unit = _unit(err["loc"]) if err["type"] in _BOUND_ERRORS else None
            msg += f" {unit}" if unit else ""
            msg += f" (got {err.get('input')!r:.40})"
        problems.append(f"{key}: {msg}")
    more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
    return problems[0] + more


_BOUND_ERRORS = frozenset({"greater_than", "greater_than_equal", "less_than", "less_than_equal"})


def _unit(loc: tuple[int | str, ...]) -> str | None:
    """The unit _bounds() gave the field at ``loc`` (a tuple's items share their field's)."""
    model: Any = Settings
    unit = None
    for part in loc:
        fields = getattr(model, "model_fields", None)
        if not isinstance(part, str) or fields is None or part not in fields:
            continue
        info = fields[part]
        model = _model_in(info.annotation)
        unit = _unit_in(info.annotation, info.json_schema_extra)
    return unit


def _model_in(annotation: Any) -> Any:
    """The table model a field holds: the model itself, or the model in ``Model | None``."""
    if getattr(annotation, "model_fields", None) is not None:
        return annotation
    return next((a for a in typing.get_args(annotation) if hasattr(a, "model_fields")), None)


def _unit_in(annotation: Any, extra: Any) -> str | None:
    if isinstance(extra, dict) and "unit" in extra:
        return str(extra["unit"])
    for arg in typing.get_args(annotation):  # tuple[X, X, X], X | None, Annotated[float, ...]
        for meta in getattr(arg, "__metadata__", ()):
            found = _unit_in(None, getattr(meta, "json_schema_extra", None))
            if found:
                return found
        found = _unit_in(arg, None)
        if found:
            return found
    return None


def _env_source(loc: tuple[int | str, ...]) -> str | None:
    """The FVS_ environment variable that set the value at ``loc`` (or a table around it)."""
    names = {name.upper(): name for name in os.environ}
    for depth in range(len(loc), 0, -1):
        candidate = "FVS_" + "__".join(str(part) for part in loc[:depth]).upper()
        if candidate in names:
            return names[candidate]
    return None
