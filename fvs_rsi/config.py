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
import os
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_settings import (
    BaseSettings,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
    TomlConfigSettingsSource,
)

_XML_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")

PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PoseConfig(_Model):
    """A KUKA-style frame: x y z in metres, a b c in degrees (R = Rz(a)·Ry(b)·Rx(c))."""

    x: FiniteFloat = 0.0
    y: FiniteFloat = 0.0
    z: FiniteFloat = 0.0
    a: FiniteFloat = 0.0
    b: FiniteFloat = 0.0
    c: FiniteFloat = 0.0


class PoscorrLimits(_Model):
    """The robot-side POSCORR limits on the *accumulated* correction, mirrored here so the
    service stops cleanly (Stop = 1) before the robot would clamp or fault."""

    lower_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (-0.5, -0.5, -0.5)
    upper_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.5, 0.5, 0.5)
    max_rot_deg: Annotated[float, Field(gt=0.0, le=180.0)] = 45.0

    @model_validator(mode="after")
    def _ordered(self) -> PoscorrLimits:
        for axis, lo, hi in zip("xyz", self.lower_m, self.upper_m, strict=True):
            if not lo < 0.0 < hi:
                raise ValueError(f"need lower_m < 0 < upper_m on {axis} (got {lo}, {hi})")
        return self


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

    @field_validator("host")
    @classmethod
    def _host_is_ip(cls, v: str) -> str:
        ipaddress.ip_address(v)
        return v

    @field_validator("allowed_robots")
    @classmethod
    def _robots_are_ips(cls, v: list[str]) -> list[str]:
        return [str(ipaddress.ip_address(item)) for item in v]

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
    cycle_s: Annotated[float, Field(gt=0.0, le=0.1)] = 0.004
    v_max: Annotated[float, Field(gt=0.0, le=2.0)] = 0.05
    w_max: Annotated[float, Field(gt=0.0, le=360.0)] = 40.0
    beta_p: Annotated[float, Field(gt=0.0, le=1.0)] = 0.001
    beta_r: Annotated[float, Field(gt=0.0, le=1.0)] = 0.001
    limiter: Literal["paper", "coupled"] = "paper"
    axis_length: Annotated[float, Field(gt=0.0, le=2.0)] = 0.1
    a_max: PositiveFloat | None = None
    alpha_max: PositiveFloat | None = None


class TargetConfig(_Model):
    """The desired hole pose in the camera frame (T_des): x y z in m, b c in deg."""

    x: FiniteFloat = 0.0
    y: FiniteFloat = 0.15
    z: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 0.6
    b: Annotated[float, Field(ge=-89.0, le=89.0)] = 0.0
    c: Annotated[float, Field(ge=-89.0, le=89.0)] = 0.0


class CameraConfig(_Model):
    mount: PoseConfig = PoseConfig()


ShareFloat = Annotated[float, Field(ge=0.0, le=1.0)]  # a share, 0..1


class SyntheticVisionConfig(_Model):
    # The hole frame in robot BASE. Default: a wall 2.4 m in front of the robot (hole axis = base
    # +X, into the wall; its x axis = base -Z, the reference direction), 1.1 m up.
    hole: PoseConfig = PoseConfig(x=2.4, y=0.0, z=1.1, a=0.0, b=90.0, c=0.0)
    hole_radius: Annotated[float, Field(gt=0.001, le=0.5)] = 0.02
    noise: bool = True
    seed: int = 0
    # The wall around the hole (width, height in m, centred on it) and the back wall seen through
    # the hole, in m behind the wall's front surface (None: nothing behind, no depth there).
    wall_size_m: tuple[PositiveFloat, PositiveFloat] = (2.0, 2.0)
    back_wall_m: Annotated[float, Field(gt=0.02, le=10.0)] | None = 0.5
    back_wall_tilt_deg: Annotated[float, Field(ge=-60.0, le=60.0)] = 0.0
    # D435 artifacts (with noise = true; sim/d435.py DepthArtifacts). Flying pixels, rim dropouts
    # and close-range speckle are OFF by default (issue #11: the detector does not yet meet every
    # bound on them; realistic values: flying_pixel_share (0.1, 0.5), rim_dropout_max 0.25,
    # close_speckle_max 0.15 = sim.d435.REALISTIC; docs/vision.md has the measured gaps).
    flying_pixel_share: tuple[ShareFloat, ShareFloat] = (0.0, 0.0)  # of the edge band, per frame
    flying_band_px: Annotated[int, Field(ge=1, le=5)] = 2
    flying_beyond_m: Annotated[float, Field(ge=0.0, le=0.2)] = 0.03
    rim_dropout_max: ShareFloat = 0.0  # share of the rim without depth, up to, per frame
    invalid_patches_per_frame: Annotated[float, Field(ge=0.0, le=50.0)] = 1.0
    close_speckle_max: ShareFloat = 0.0  # share of pixels dropped at the minimum range

    @model_validator(mode="after")
    def _share_ordered(self) -> SyntheticVisionConfig:
        if self.flying_pixel_share[0] > self.flying_pixel_share[1]:
            raise ValueError("flying_pixel_share must be [low, high] with low <= high")
        return self


class VisionConfig(_Model):
    source: Literal["realsense", "playback", "synthetic"] = "synthetic"
    fusion: Literal["base", "camera"] = "base"
    max_age_s: Annotated[float, Field(gt=0.0, le=5.0)] = 0.2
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
    expected_radius_m: Annotated[float, Field(gt=0.002, le=0.5)] = 0.02
    radius_tolerance: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.3
    max_jump_m: PositiveFloat = 0.02
    max_jump_deg: PositiveFloat = 3.0
    synthetic: SyntheticVisionConfig = SyntheticVisionConfig()

    @model_validator(mode="after")
    def _playback_has_file(self) -> VisionConfig:
        if self.source == "playback" and self.playback_file is None:
            raise ValueError("source = 'playback' needs playback_file")
        return self


class SafetyConfig(_Model):
    """How the supervisor brings the step down when it stops trusting the hole pose."""

    decel: Annotated[float, Field(gt=0.0, le=20.0)] = 0.5  # m/s², translation ramp-down
    alpha_decel: Annotated[float, Field(gt=0.0, le=3600.0)] = 400.0  # deg/s², rotation ramp-down
    stop_cycles: Annotated[int, Field(ge=1, le=1000)] = 10


# [min, max, step]: every value min, min + step, ... up to max (inclusive).
RangeTriple = tuple[FiniteFloat, FiniteFloat, FiniteFloat]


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


# Set only for the duration of one load_settings() call: pydantic-settings picks its sources in
# a classmethod, so the file to read has to reach it from outside the instance.
_toml_path_for_load: Path | None = None


class ConfigError(Exception):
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
            raise ConfigError(f"config error: {where}: file not found")
        if not file.is_file():
            raise ConfigError(f"config error: {where}: not a regular file")
        try:
            with file.open("rb") as fh:
                tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"config error: {where}: not valid TOML: {exc}") from None
        except UnicodeDecodeError as exc:  # tomllib decodes first; that error is not its own
            raise ConfigError(
                f"config error: {where}: not valid TOML: not UTF-8 text (byte {exc.start})"
            ) from None
        except OSError as exc:
            raise ConfigError(f"config error: {where}: cannot read: {exc.strerror}") from None
        _toml_path_for_load = file
    try:
        return Settings(**overrides)
    except ValidationError as exc:
        raise ConfigError(f"config error: {where}: {_first_problem(exc)}") from None
    except ValueError as exc:  # e.g. an env var whose JSON cannot be decoded
        raise ConfigError(f"config error: {where}: {exc}") from None
    finally:
        _toml_path_for_load = None


def _first_problem(exc: ValidationError) -> str:
    problems = []
    for err in exc.errors(include_url=False):
        key = ".".join(str(part) for part in err["loc"]) or "(top level)"
        env_var = _env_source(err["loc"])
        if env_var is not None:  # the value came from the environment, not from the file
            key += f" (from {env_var})"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        elif not isinstance(err.get("input"), dict | list):
            msg += f" (got {err.get('input')!r:.40})"
        problems.append(f"{key}: {msg}")
    more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
    return problems[0] + more


def _env_source(loc: tuple[int | str, ...]) -> str | None:
    """The FVS_ environment variable that set the value at ``loc`` (or a table around it)."""
    names = {name.upper(): name for name in os.environ}
    for depth in range(len(loc), 0, -1):
        candidate = "FVS_" + "__".join(str(part) for part in loc[:depth]).upper()
        if candidate in names:
            return names[candidate]
    return None
