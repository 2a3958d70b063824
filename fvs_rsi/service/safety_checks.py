"""Checks before ``serve`` answers anyone: defaults that cannot move a real robot by mistake.

A simulated camera (synthetic, playback) sees a hole that is not in the cell; served to a real
controller it drives the robot toward it at full speed. So a simulated camera is served only
where nothing but this machine can reach it (a loopback [rsi] host, or allowed_robots all on
loopback), unless ``[vision] simulated_camera_with_real_robot = true`` says a person meant it.
A real [rsi] host with an empty allowed_robots would answer any sender on the network: that
needs the explicit ``allowed_robots = ["*"]``. A live camera that is not plugged in is a start-up
error, not a service that runs blind.
"""

from __future__ import annotations

import ipaddress

from fvs_rsi.config import ANY_ROBOT, Settings, VisionConfig
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.robot_address import parse_robot

SIMULATED_SOURCES = ("synthetic", "playback")


class UnsafeStart(FvsRsiError, ValueError):
    """serve must not start with this config; the message is one line naming the key."""


def simulated_with_real_robot(settings: Settings, with_vision: bool) -> bool:
    """True when a simulated camera may answer a non-loopback robot (the user said so): every
    summary line then carries a warning."""
    return (
        with_vision
        and settings.vision.source in SIMULATED_SOURCES
        and settings.vision.simulated_camera_with_real_robot
        and not _loopback_only(settings)
    )


def check_serve_start(settings: Settings, with_vision: bool) -> None:
    """Everything serve checks before binding: safe defaults, then the camera is there."""
    check_serve_safety(settings, with_vision)
    if with_vision:
        check_camera_present(settings.vision)


def check_serve_safety(settings: Settings, with_vision: bool) -> None:
    """Raise UnsafeStart when this config could move a real robot by mistake."""
    rsi = settings.rsi
    host_is_loopback = ipaddress.ip_address(rsi.host).is_loopback
    if not host_is_loopback and not rsi.allowed_robots:
        raise UnsafeStart(
            f"[rsi] allowed_robots is empty but [rsi] host {rsi.host} is not loopback: list the "
            f'robot controller\'s address, or allowed_robots = ["{ANY_ROBOT}"] to answer anyone'
        )
    vision = settings.vision
    if (
        with_vision
        and vision.source in SIMULATED_SOURCES
        and not vision.simulated_camera_with_real_robot
        and not _loopback_only(settings)
    ):
        raise UnsafeStart(
            f"[vision] source = {vision.source!r} is a simulated camera: it serves only robots "
            "on loopback ([rsi] host 127.0.0.1 or allowed_robots on 127.0.0.0/8); set [vision] "
            "simulated_camera_with_real_robot = true if a real robot is meant to follow it"
        )


def _loopback_only(settings: Settings) -> bool:
    """Only this machine's own addresses can be answered."""
    rsi = settings.rsi
    if ipaddress.ip_address(rsi.host).is_loopback:
        return True
    robots = rsi.allowed_robots
    return (
        bool(robots)
        and ANY_ROBOT not in robots
        and all(ipaddress.ip_address(parse_robot(robot)[0]).is_loopback for robot in robots)
    )


def check_camera_present(vision: VisionConfig) -> None:
    """With ``source = "realsense"``: the camera (``[vision] serial`` if set) must be there."""
    if vision.source != "realsense":
        return
    from fvs_rsi.vision.devices import list_realsense  # librealsense only when it is needed

    try:
        serials = [device.serial for device in list_realsense()]
    except (ImportError, RuntimeError) as exc:  # e.g. libusb-1.0 missing
        raise UnsafeStart(
            f"[vision] source = 'realsense': librealsense cannot run: {exc}"
        ) from None
    if vision.serial:
        if vision.serial not in serials:
            found = ", ".join(serials) or "none"
            raise UnsafeStart(
                f"[vision] serial {vision.serial}: no such RealSense camera connected "
                f"(found: {found}); use --no-vision to serve zero corrections"
            )
    elif not serials:
        raise UnsafeStart(
            "[vision] source = 'realsense': no RealSense camera connected (check USB 3 cable "
            "and udev rules); use --no-vision to serve zero corrections"
        )
