"""The camera step -> RKorr conversion inverts apply_relative_correction exactly; the float
correction is the numpy reference."""

import numpy as np
import pytest

from fvs_rsi import rot3
from fvs_rsi.control.correction import camera_step_to_rkorr, correction_frame, step_to_rkorr
from fvs_rsi.control.rkorr import apply_correction, apply_relative_correction
from fvs_rsi.pose import (
    make_transform,
    pose_to_matrix,
    rot_x_deg,
    rot_y_deg,
    rot_z_deg,
    rotvec_to_matrix,
)


def random_pose(rng: np.random.Generator, b_deg: float) -> np.ndarray:
    return pose_to_matrix(
        *rng.uniform(-2.0, 2.0, 3), rng.uniform(-180, 180), b_deg, rng.uniform(-180, 180)
    )


B_VALUES = [0.0, 37.0, -62.0, 89.999, 90.0, -89.9999999, -90.0]


@pytest.mark.parametrize("frame", ["base", "tool"])
@pytest.mark.parametrize("tcp_b", B_VALUES)
def test_applying_the_increment_moves_the_camera_by_the_step(frame: str, tcp_b: float) -> None:
    rng = np.random.default_rng([B_VALUES.index(tcp_b), frame == "tool"])
    for _ in range(40):
        t_base_tcp = random_pose(rng, tcp_b)
        mount = random_pose(rng, float(rng.choice([rng.uniform(-90, 90), 90.0, -90.0])))
        mount[:3, 3] *= 0.2
        # Servo-sized steps (no turn about the optical axis) and large general ones.
        scale = rng.choice([2e-4, 0.05])
        dp = rng.normal(size=3) * scale
        drot = rng.normal(size=3) * scale * 5
        dxyz_mm, dabc_deg = camera_step_to_rkorr(dp, drot, t_base_tcp, mount, frame)
        after = apply_relative_correction(t_base_tcp, np.array(dxyz_mm) * 1e-3, dabc_deg, frame)
        wanted = t_base_tcp @ mount @ make_transform(rotvec_to_matrix(drot), dp)
        assert np.abs(after @ mount - wanted).max() < 1e-9


def test_zero_step_is_a_zero_increment() -> None:
    t = pose_to_matrix(1.2, -0.3, 0.9, 10.0, 80.0, 5.0)
    mount = pose_to_matrix(0.08, 0.0, 0.0, 0.0, 90.0, 0.0)
    for frame in ("base", "tool"):
        dxyz, dabc = camera_step_to_rkorr(np.zeros(3), np.zeros(3), t, mount, frame)
        assert dxyz == (0.0, 0.0, 0.0)
        assert dabc == pytest.approx((0.0, 0.0, 0.0), abs=1e-300)


def test_a_turn_of_the_camera_swings_the_tcp_on_the_lever_arm() -> None:
    # Camera 100 mm ahead of the TCP along tool x (identity rotation); the camera turns +1° about
    # its own z. In TOOL the TCP must rotate 1° about z and move sideways so the camera stays put.
    mount = make_transform(np.eye(3), (0.1, 0.0, 0.0))
    dxyz, dabc = camera_step_to_rkorr(
        np.zeros(3), np.radians([0.0, 0.0, 1.0]), np.eye(4), mount, "tool"
    )
    assert dabc == pytest.approx((1.0, 0.0, 0.0))
    c, s = np.cos(np.radians(1.0)), np.sin(np.radians(1.0))
    assert dxyz == pytest.approx((100.0 * (1 - c), -100.0 * s, 0.0))


def test_unknown_frame_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown correction frame"):
        camera_step_to_rkorr(np.zeros(3), np.zeros(3), np.eye(4), np.eye(4), "world")  # type: ignore[arg-type]


def _reference_applied(t: np.ndarray, dp_m: np.ndarray, dabc_deg, frame: str) -> np.ndarray:
    """KUKA #RELATIVE in numpy, from the elementary rotations (the float code's reference)."""
    d_rot = rot_z_deg(dabc_deg[0]) @ rot_y_deg(dabc_deg[1]) @ rot_x_deg(dabc_deg[2])
    if frame == "base":
        return make_transform(d_rot @ t[:3, :3], t[:3, 3] + dp_m)
    return t @ make_transform(d_rot, dp_m)


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_the_float_correction_is_the_numpy_reference(frame: str) -> None:
    rng = np.random.default_rng(3 + (frame == "tool"))
    for _ in range(300):
        t = random_pose(rng, rng.uniform(-90, 90))
        dp = rng.normal(size=3) * 1e-3
        dabc = rng.uniform(-5.0, 5.0, 3)
        rot, p = apply_correction(*rot3.of_rows(t.tolist()), tuple(dp), tuple(dabc), frame)
        got = np.array(rot3.transform_rows(rot, p))
        assert np.abs(got - _reference_applied(t, dp, dabc, frame)).max() < 1e-12


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_the_written_out_conversion_is_rot3s_to_the_bit(frame: str) -> None:
    # step_to_rkorr writes its three products out (issue 14); what is sent, and so the last
    # check, depends on every bit: it must be the rot3 composition it stands for.
    rng = np.random.default_rng(11 + (frame == "tool"))
    mount = rot3.of_rows(random_pose(rng, 20.0).tolist())
    for _ in range(300):
        r_tcp = rot3.of_rows(random_pose(rng, rng.uniform(-90, 90)).tolist())[0]
        to_frame, lever = correction_frame(r_tcp, mount[0], mount[1], frame)
        dp = tuple(rng.normal(size=3) * 1e-4)
        drot = tuple(rng.normal(size=3) * 1e-3)
        r_delta = rot3.from_rotvec(*rot3.rotate(to_frame, drot))
        t, swing = rot3.rotate(to_frame, dp), rot3.rotate(r_delta, lever)
        dxyz = tuple((t[i] + lever[i] - swing[i]) * 1e3 for i in range(3))
        assert step_to_rkorr(dp, drot, to_frame, lever) == (dxyz, rot3.to_abc_deg(r_delta))
