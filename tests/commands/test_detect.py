import json
import time

import numpy as np
import pytest
from PIL import Image

from fvs_rsi.cli import main
from fvs_rsi.vision.frames import wall_minus_monotonic_s
from fvs_rsi.vision.intrinsics import Intrinsics
from fvs_rsi.vision.software_device import SoftwareDepthCamera
from sim.d435 import DepthArtifacts, SyntheticD435
from sim.scene import Hole
from tests.vision.scenes import wall_ahead

HOLE = (0.03, -0.02, 0.6)


@pytest.fixture(scope="module")
def frame():
    return SyntheticD435(seed=4).render(
        wall_ahead(0.6, holes=(Hole(0.03, -0.02, 0.02),)), np.eye(4)
    )


def detect(capsys, *argv: str) -> tuple[int, dict | None, str]:
    rc = main(["detect", *map(str, argv)])
    out, err = capsys.readouterr()
    return rc, (json.loads(out) if rc == 0 else None), err


def check_found(result: dict) -> None:
    assert result["found"] and result["reason"] is None
    np.testing.assert_allclose(result["position_m"], HOLE, atol=1e-3)
    assert result["axis"][2] > 0.999 and result["x_axis"][1] > 0.999  # default ref: camera +y
    assert result["radius_m"] == pytest.approx(0.02, abs=1e-3)
    assert result["quality"]["score"] > 0.8 and result["quality"]["selection"] == "only"
    assert result["time_ms"] > 0.0


def test_png_16_bit(tmp_path, capsys, frame):
    path = tmp_path / "depth.png"
    Image.fromarray(frame.depth).save(path)
    rc, result, _ = detect(capsys, path)
    assert rc == 0
    check_found(result)


def test_npy_integers_with_intrinsics_and_floats_in_metres(tmp_path, capsys, frame):
    ints, floats, intr = tmp_path / "d.npy", tmp_path / "m.npy", tmp_path / "intr.json"
    np.save(ints, frame.depth)
    np.save(floats, frame.depth * 0.001)
    intr.write_text(json.dumps(frame.intrinsics.to_dict()))
    rc, result, _ = detect(capsys, ints, "--intrinsics", intr, "--depth-units", "0.001")
    assert rc == 0
    check_found(result)
    rc, result, _ = detect(capsys, floats, "--reference-dir", "1,0,0")
    assert rc == 0 and result["found"] and result["x_axis"][0] > 0.999


def test_db3_recording_frame_n(tmp_path, capsys):
    intr = Intrinsics(640, 480, 384.0, 384.0, 319.5, 239.5)
    cam = SyntheticD435(intrinsics=intr, seed=1)
    path = tmp_path / "rec.db3"
    offset = wall_minus_monotonic_s()
    with SoftwareDepthCamera(intr, record_to=path) as dev:
        for k in range(3):
            scene = wall_ahead(0.6, holes=(Hole(0.02 * k, 0.0, 0.02),))
            dev.push(cam.render(scene, np.eye(4)).depth, (time.monotonic() + offset) * 1e3, k)
    rc, result, _ = detect(capsys, path, "--frame", "2")
    assert rc == 0 and result["found"]
    np.testing.assert_allclose(result["position_m"], (0.04, 0.0, 0.6), atol=1e-3)
    assert result["intrinsics"]["width"] == 640 and result["intrinsics"]["fx"] == 384.0
    rc, _, err = detect(capsys, path, "--frame", "3")
    assert rc == 2 and "has 3 depth frame(s)" in err
    rc, _, err = detect(capsys, path, "--intrinsics", tmp_path / "x.json")
    assert rc == 2 and "own intrinsics" in err


def test_no_hole_is_a_result_not_an_error(tmp_path, capsys):
    path = tmp_path / "wall.npy"
    cam = SyntheticD435(artifacts=DepthArtifacts(invalid_patches_per_frame=0.0), seed=2)
    np.save(path, cam.render(wall_ahead(0.7, holes=()), np.eye(4)).depth)
    rc, result, _ = detect(capsys, path)
    assert rc == 0 and not result["found"] and result["reason"] == "no_hole"
    assert result["position_m"] is None and result["quality"] is None


def test_bad_inputs_exit_2_with_one_line(tmp_path, capsys, frame):
    eight_bit = tmp_path / "gray.png"
    Image.fromarray((frame.depth // 256).astype(np.uint8)).save(eight_bit)
    not_png = tmp_path / "junk.png"
    not_png.write_bytes(b"\x89PNG but not really")
    small = tmp_path / "small.npy"
    np.save(small, np.zeros((240, 424), np.uint16))
    cube = tmp_path / "cube.npy"
    np.save(cube, np.zeros((2, 480, 848), np.uint16))
    texts = tmp_path / "texts.npy"
    np.save(texts, np.array([["a"] * 848] * 480))
    good = tmp_path / "good.npy"
    np.save(good, frame.depth)
    wrong_size = tmp_path / "intr640.json"
    wrong_size.write_text(json.dumps({**frame.intrinsics.to_dict(), "width": 640}))
    bad_json = tmp_path / "bad.json"
    bad_json.write_text("{width: 848")
    missing_key = tmp_path / "missing.json"
    missing_key.write_text(json.dumps({"width": 848, "height": 480}))
    cases = [
        ((tmp_path / "none.png",), "file not found"),
        ((tmp_path / "depth.tiff",), "not a .png, .npy, .db3 or .bag"),
        ((eight_bit,), "not a 16-bit"),
        ((not_png,), "cannot read as PNG"),
        ((small,), "give --intrinsics"),
        ((cube,), "2-D depth image"),
        ((texts,), "not a number type"),
        ((good, "--intrinsics", wrong_size), "intrinsics are for 640x480, the image is 848x480"),
        ((good, "--intrinsics", bad_json), "not valid JSON"),
        ((good, "--intrinsics", missing_key), "missing fx"),
        ((good, "--intrinsics", tmp_path / "nope.json"), "cannot read intrinsics"),
        ((good, "--depth-units", "-1"), "--depth-units"),
        ((good, "--reference-dir", "0,0"), "--reference-dir"),
        ((good, "--reference-dir", "0,0,0"), "--reference-dir"),
        ((good, "--frame", "1"), "--frame is for recordings"),
        ((tmp_path / "none.db3",), "file not found"),
    ]
    for argv, message in cases:
        rc, _, err = detect(capsys, *argv)
        assert rc == 2, argv
        assert message in err, (argv, err)
        assert err.count("\n") == 1 and "Traceback" not in err


def test_forged_headers_exit_2_without_allocating(tmp_path, capsys) -> None:
    from tests.test_files import npy_declaring, png_declaring

    cases = [
        (png_declaring(tmp_path / "bomb60k.png", 60000, 60000), "declares 60000x60000 pixels"),
        (png_declaring(tmp_path / "bomb12k.png", 12000, 12000), "declares 12000x12000 pixels"),
        (npy_declaring(tmp_path / "forged.npy", (100000, 100000), "<f8", b""), "100000x100000"),
        (npy_declaring(tmp_path / "short.npy", (480, 848), "<u2", b"\0" * 10), "holds 10"),
    ]
    for path, message in cases:
        rc, _, err = detect(capsys, path)
        assert rc == 2, path
        assert message in err and "Traceback" not in err and err.count("\n") == 1
