"""Bad files and config shapes that tests/test_config.py, tests/commands/ and tests/vision/ do
not already cover: each is one clear line and exit 2, never a traceback. (Values of the wrong
type and unknown keys per table: tests/test_config.py; bad PNG/NPY/intrinsics for detect:
tests/commands/test_detect.py; missing/junk recordings for PlaybackSource:
tests/vision/test_software_device.py.)"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from fvs_rsi.cli import main
from fvs_rsi.service.app import check_recording
from fvs_rsi.vision.frames import wall_minus_monotonic_s
from fvs_rsi.vision.intrinsics import Intrinsics
from fvs_rsi.vision.software_device import SoftwareDepthCamera


def one_line_error(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    rc = main([*argv])
    out, err = capsys.readouterr()
    assert rc == 2, (argv, out, err)
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("junk.db3", b"not a recording", "file is not a database"),
        ("junk.bag", b"not a recording", "cannot play back a depth stream"),
        ("empty.db3", b"", "cannot play back a depth stream"),
        ("cut.db3", None, "cannot play back a depth stream"),  # a real recording, truncated
    ],
)
def test_detect_on_a_corrupt_recording(tmp_path, capsys, name, content, message) -> None:
    path = tmp_path / name
    if content is None:
        record(tmp_path / "whole.db3", 3)
        whole = (tmp_path / "whole.db3").read_bytes()
        path.write_bytes(whole[: len(whole) // 3])
    else:
        path.write_bytes(content)
    err = one_line_error(capsys, "detect", str(path))
    assert str(path) in err and message in err


def test_detect_on_a_folder_named_like_a_recording(tmp_path, capsys) -> None:
    (tmp_path / "dir.db3").mkdir()
    assert "dir.db3" in one_line_error(capsys, "detect", str(tmp_path / "dir.db3"))


def test_detect_on_pngs_of_the_wrong_size_or_kind(tmp_path, capsys) -> None:
    small = tmp_path / "small.png"
    Image.fromarray(np.full((100, 200), 600, np.uint16)).save(small)
    assert "image is 200x100: give --intrinsics" in one_line_error(capsys, "detect", str(small))
    vga = tmp_path / "vga.png"
    Image.fromarray(np.full((480, 640), 600, np.uint16)).save(vga)
    intr = tmp_path / "d435.json"
    intr.write_text(json.dumps(Intrinsics(848, 480, 424.0, 424.0, 423.5, 239.5).to_dict()))
    err = one_line_error(capsys, "detect", str(vga), "--intrinsics", str(intr))
    assert "intrinsics are for 848x480, the image is 640x480" in err
    rgb = tmp_path / "rgb.png"
    Image.fromarray(np.zeros((480, 848, 3), np.uint8)).save(rgb)
    assert "not a 16-bit" in one_line_error(capsys, "detect", str(rgb))
    cut = tmp_path / "cut.png"
    cut.write_bytes(small.read_bytes()[:60])
    assert "cannot read as PNG" in one_line_error(capsys, "detect", str(cut))


def record(path: Path, frames: int) -> None:
    intr = Intrinsics(640, 480, 384.0, 384.0, 319.5, 239.5)
    offset = wall_minus_monotonic_s()
    with SoftwareDepthCamera(intr, record_to=path) as dev:
        for k in range(frames):
            dev.push(np.full((480, 640), 600 + k, np.uint16), (time.monotonic() + offset) * 1e3, k)


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("none.db3", None, "file not found"),
        ("junk.db3", b"not a recording", "cannot play back a depth stream"),
        ("depth.txt", b"x", "not a .db3 or .bag recording"),
    ],
)
def test_serve_refuses_a_recording_it_cannot_play(tmp_path, capsys, name, content, message):
    """Without this check the camera worker would die at every restart while the service
    served on blind, with exit 0 at the end."""
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    cfg = tmp_path / "cell.toml"
    cfg.write_text(
        f'[rsi]\nhost = "127.0.0.1"\nport = 0\n[vision]\nsource = "playback"\n'
        f"playback_file = {json.dumps(str(path))}\n"
    )
    err = one_line_error(capsys, "serve", "--config", str(cfg))
    assert err.startswith("fvs-rsi serve: ") and str(path) in err and message in err


def test_a_good_recording_passes_the_check(tmp_path) -> None:
    record(tmp_path / "good.db3", 2)
    check_recording(tmp_path / "good.db3")


@pytest.mark.parametrize(
    ("toml", "key"),
    [
        ('[rsi]\nallowed_robots = "127.0.0.1"\n', "rsi.allowed_robots"),
        ("[vision.synthetic]\nhole = 3\n", "vision.synthetic.hole"),
        ("[camera]\nmount = [0.08, 0, 0]\n", "camera.mount"),
        ("rsi = 5\n", "rsi"),
        ('[rsi]\nextra_answer = { "DiO" = 1 }\n', "rsi.extra_answer.DiO"),
    ],
)
def test_serve_config_of_the_wrong_shape(tmp_path, capsys, toml: str, key: str) -> None:
    cfg = tmp_path / "cell.toml"
    cfg.write_text(toml)
    err = one_line_error(capsys, "serve", "--config", str(cfg))
    assert f"{cfg}: {key}: " in err
