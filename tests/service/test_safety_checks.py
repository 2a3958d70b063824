"""fvs_rsi.service.safety_checks: a config that could move a real robot by mistake is refused."""

from __future__ import annotations

import pytest

from fvs_rsi.config import Settings, VisionConfig
from fvs_rsi.service.safety_checks import (
    UnsafeStart,
    check_camera_present,
    check_serve_safety,
    simulated_with_real_robot,
)
from fvs_rsi.vision.devices import list_realsense


def settings(
    host: str, robots: list[str], source: str = "realsense", real: bool = False
) -> Settings:
    vision = {"source": source, "simulated_camera_with_real_robot": real}
    if source == "playback":
        vision["playback_file"] = "run.db3"
    return Settings(rsi={"host": host, "allowed_robots": robots}, vision=vision)


def test_default_camera_is_the_real_one() -> None:
    assert Settings().vision.source == "realsense"


def test_real_host_with_empty_allowed_robots_is_refused_naming_the_key() -> None:
    with pytest.raises(UnsafeStart, match=r"\[rsi\] allowed_robots is empty"):
        check_serve_safety(settings("0.0.0.0", []), with_vision=False)
    with pytest.raises(UnsafeStart, match="allowed_robots"):
        check_serve_safety(settings("192.168.1.5", []), with_vision=True)


@pytest.mark.parametrize(
    ("host", "robots"),
    [("127.0.0.1", []), ("0.0.0.0", ["*"]), ("0.0.0.0", ["192.168.1.10"]), ("::1", [])],
)
def test_real_camera_may_serve(host: str, robots: list[str]) -> None:
    check_serve_safety(settings(host, robots), with_vision=True)


@pytest.mark.parametrize("source", ["synthetic", "playback"])
@pytest.mark.parametrize(
    ("host", "robots"), [("0.0.0.0", ["*"]), ("0.0.0.0", ["192.168.1.10", "127.0.0.1"])]
)
def test_simulated_camera_is_refused_for_a_real_robot(
    source: str, host: str, robots: list[str]
) -> None:
    with pytest.raises(UnsafeStart, match=r"simulated camera.*simulated_camera_with_real_robot"):
        check_serve_safety(settings(host, robots, source), with_vision=True)
    # without a camera nothing moves: zeros may go to anyone allowed
    check_serve_safety(settings(host, robots, source), with_vision=False)


@pytest.mark.parametrize(("host", "robots"), [("127.0.0.1", []), ("0.0.0.0", ["127.0.0.2"])])
def test_simulated_camera_serves_loopback_robots(host: str, robots: list[str]) -> None:
    s = settings(host, robots, "synthetic")
    check_serve_safety(s, with_vision=True)
    assert not simulated_with_real_robot(s, with_vision=True)


def test_the_override_lets_it_serve_and_is_flagged() -> None:
    s = settings("0.0.0.0", ["192.168.1.10"], "synthetic", real=True)
    check_serve_safety(s, with_vision=True)
    assert simulated_with_real_robot(s, with_vision=True)
    assert not simulated_with_real_robot(s, with_vision=False)


def test_any_robot_must_stand_alone() -> None:
    with pytest.raises(ValueError, match="only entry"):
        Settings(rsi={"allowed_robots": ["*", "10.0.0.1"]})


@pytest.mark.skipif(len(list_realsense()) > 0, reason="a RealSense camera is connected")
def test_missing_camera_is_named() -> None:
    with pytest.raises(UnsafeStart, match="no RealSense camera connected"):
        check_camera_present(VisionConfig())
    with pytest.raises(UnsafeStart, match="serial 123456789012: no such RealSense camera"):
        check_camera_present(VisionConfig(serial="123456789012"))
    check_camera_present(VisionConfig(source="synthetic"))


@pytest.mark.parametrize(("real", "warned"), [(True, True), (False, False)])
def test_every_summary_line_warns_of_a_simulated_camera_for_a_real_robot(
    real: bool, warned: bool
) -> None:
    from fvs_rsi.service.runner import SIMULATED_CAMERA_WARNING, Service
    from fvs_rsi.service.udp import RsiDatagramProtocol

    s = settings("0.0.0.0", ["192.168.1.10"], "synthetic", real=real)
    service = Service(s, vision=object())  # a stand-in: only "is there a camera" matters here
    service.protocol = RsiDatagramProtocol(service.core, None, frozenset())
    lines = [service.summary_fields() for _ in range(3)]
    assert all((line.get("warning") == SIMULATED_CAMERA_WARNING) is warned for line in lines)
