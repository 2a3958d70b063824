"""The solver on observations made from a known mount and hole: it recovers them, tolerates the
camera's noise and a wild detection, and refuses pose sets that leave a direction open."""

from __future__ import annotations

import numpy as np
import pytest

from fvs_rsi.calibrate.poses import calibration_viewpoints
from fvs_rsi.calibrate.solve import (
    MAX_CONDITION,
    CalibrationInputError,
    Observation,
    describe_direction,
    solve_mount,
)
from fvs_rsi.pose import invert, pose_to_matrix, rotation_angle_deg
from fvs_rsi.scan.grid import Viewpoint

TRUE_MOUNT = pose_to_matrix(0.05, -0.03, 0.08, 5.0, -3.0, 2.0)
BELIEVED = np.eye(4)
HOLE = pose_to_matrix(2.4, 0.1, 1.1, 0.0, 90.0, 0.0)  # axis = base +X, into the wall


def observe(
    viewpoints: list[Viewpoint],
    frames: int = 1,
    sigma_mm: float = 0.0,
    sigma_deg: float = 0.0,
    seed: int = 0,
) -> list[Observation]:
    rng = np.random.default_rng(seed)
    out = []
    for vp in viewpoints:
        t_base_cam = HOLE @ vp.t_hole_cam()
        t_base_tcp = t_base_cam @ invert(TRUE_MOUNT)
        t_cam_hole = invert(t_base_cam) @ HOLE
        for _ in range(frames):
            centre = t_cam_hole[:3, 3] + rng.normal(0.0, sigma_mm * 1e-3, 3)
            axis = t_cam_hole[:3, 2] + rng.normal(0.0, np.radians(sigma_deg), 3)
            out.append(Observation(t_base_tcp, centre, axis / np.linalg.norm(axis)))
    return out


def mount_error(t_est: np.ndarray) -> tuple[float, float]:
    err = invert(TRUE_MOUNT) @ t_est
    return float(np.linalg.norm(err[:3, 3])) * 1e3, rotation_angle_deg(err[:3, :3])


def test_exact_observations_give_the_true_mount_and_hole() -> None:
    cal = solve_mount(observe(calibration_viewpoints(15)), BELIEVED)
    err_mm, err_deg = mount_error(cal.t_tcp_cam)
    assert err_mm < 1e-6 and err_deg < 1e-6
    assert np.allclose(cal.hole_centre_base_m, HOLE[:3, 3], atol=1e-9)
    assert np.allclose(cal.hole_axis_base, HOLE[:3, 2], atol=1e-9)
    assert cal.observable and cal.condition < MAX_CONDITION
    assert cal.rms_point_mm < 1e-6 and cal.rms_axis_deg < 1e-6


def test_noisy_observations_stay_within_a_millimetre_and_a_fifth_of_a_degree() -> None:
    # D435-like at 0.45–0.9 m: ~1 mm on the centre, ~0.3° on the axis; 15 poses, 5 frames each
    obs = observe(calibration_viewpoints(15), frames=5, sigma_mm=1.0, sigma_deg=0.3, seed=3)
    cal = solve_mount(obs, BELIEVED)
    err_mm, err_deg = mount_error(cal.t_tcp_cam)
    assert err_mm < 1.0 and err_deg < 0.2, (err_mm, err_deg)
    assert cal.observable
    assert 0.5 < cal.rms_point_mm < 3.0  # the noise shows in the residuals, not more


def test_a_wild_detection_does_not_pull_the_result() -> None:
    obs = observe(calibration_viewpoints(15), frames=3, sigma_mm=0.5, sigma_deg=0.2, seed=1)
    clean = solve_mount(obs, BELIEVED)
    wild = obs[7]
    obs[7] = Observation(
        wild.t_base_tcp, wild.centre_cam_m + np.array([0.05, -0.04, 0.1]), wild.axis_cam
    )
    cal = solve_mount(obs, BELIEVED)
    shift = invert(clean.t_tcp_cam) @ cal.t_tcp_cam
    assert np.linalg.norm(shift[:3, 3]) * 1e3 < 0.05 and rotation_angle_deg(shift[:3, :3]) < 0.01
    assert cal.outliers == 1 and int(np.argmax(cal.point_residuals_mm)) == 7


def test_one_orientation_only_is_refused() -> None:
    # Distance changes only: the mount's translation and the hole's centre trade off exactly.
    vps = [Viewpoint(d, 0.0, 0.0, 0.0) for d in np.linspace(0.45, 0.9, 8)]
    cal = solve_mount(observe(vps, sigma_mm=0.3, seed=2), BELIEVED)
    assert not cal.observable and cal.condition > MAX_CONDITION
    assert cal.unobservable_mount_direction is not None
    assert "translation" in describe_direction(cal.unobservable_mount_direction)


def test_tilts_about_one_axis_only_are_refused() -> None:
    # Rotations about one axis leave the mount's translation along that axis open.
    vps = [Viewpoint(0.6, 0.0, theta, 0.0) for theta in np.linspace(-15.0, 15.0, 9)]
    cal = solve_mount(observe(vps), BELIEVED)
    assert not cal.observable


@pytest.mark.parametrize(
    ("mangle", "message"),
    [
        (lambda obs: obs[:2], "at least 3"),
        (
            lambda obs: [
                *obs[:-1],
                Observation(obs[-1].t_base_tcp, obs[-1].centre_cam_m * np.nan, obs[-1].axis_cam),
            ],
            "not finite",
        ),
        (
            lambda obs: [
                *obs[:-1],
                Observation(obs[-1].t_base_tcp, obs[-1].centre_cam_m, obs[-1].axis_cam * 2.0),
            ],
            "unit",
        ),
    ],
)
def test_unusable_observations_are_an_input_error(mangle, message: str) -> None:
    with pytest.raises(CalibrationInputError, match=message):
        solve_mount(mangle(observe(calibration_viewpoints(5))), BELIEVED)
