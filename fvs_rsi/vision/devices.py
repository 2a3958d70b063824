"""The RealSense cameras librealsense can see right now (for serve's start check and doctor)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class RealSenseDevice:
    name: str
    serial: str
    firmware: str
    usb_type: str  # "3.2", "2.1", ... as librealsense reports it; "" where it does not


def list_realsense() -> list[RealSenseDevice]:
    """Every connected device; [] when there is none (or librealsense cannot enumerate)."""
    import pyrealsense2 as rs

    devices = []
    for dev in rs.context().query_devices():
        devices.append(
            RealSenseDevice(
                name=_info(dev, rs.camera_info.name),
                serial=_info(dev, rs.camera_info.serial_number),
                firmware=_info(dev, rs.camera_info.firmware_version),
                usb_type=_info(dev, rs.camera_info.usb_type_descriptor),
            )
        )
    return devices


def _info(dev: object, key: object) -> str:
    return str(dev.get_info(key)) if dev.supports(key) else ""  # type: ignore[attr-defined]
