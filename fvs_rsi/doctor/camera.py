"""The RealSense cameras this PC sees, against [vision]."""

from __future__ import annotations

from fvs_rsi.config import VisionConfig
from fvs_rsi.doctor.result import Check
from fvs_rsi.vision.devices import RealSenseDevice, list_realsense


def check_camera(vision: VisionConfig) -> Check:
    try:
        devices = list_realsense()
    except (ImportError, RuntimeError) as exc:  # librealsense missing or libusb not loadable
        return Check("camera", "fail", f"librealsense unusable: {exc}", "install libusb-1.0-0")
    return camera_check(vision, devices)


def camera_check(vision: VisionConfig, devices: list[RealSenseDevice]) -> Check:
    listed = "; ".join(
        f"{d.name} serial {d.serial} firmware {d.firmware} USB {d.usb_type or '?'}" for d in devices
    )
    found = listed or "no RealSense device"
    if vision.source != "realsense":
        return Check(
            "camera",
            "warn",
            f"[vision] source = {vision.source!r} (simulated); {found}",
            'a real cell uses [vision] source = "realsense"',
        )
    if vision.serial and vision.serial not in {d.serial for d in devices}:
        return Check(
            "camera",
            "fail",
            f"[vision] serial {vision.serial} not connected; {found}",
            "plug it in (USB 3 port), or correct [vision] serial",
        )
    if not devices:
        return Check(
            "camera",
            "fail",
            found,
            "plug the D435 into a USB 3 port; check udev rules (librealsense)",
        )
    chosen = next((d for d in devices if d.serial == vision.serial), devices[0])
    if not chosen.usb_type.startswith("3"):
        return Check(
            "camera",
            "warn",
            listed,
            f"{chosen.serial} is on USB {chosen.usb_type or '?'}: "
            f"{vision.width}x{vision.height} @ {vision.fps} fps needs USB 3",
        )
    return Check("camera", "ok", listed)
