import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.pose import angle_between_deg
from fvs_rsi.vision.hole_frame import MIN_REFERENCE_IN_PLANE, ReferenceParallelError, hole_frame
from fvs_rsi.vision.intrinsics import D435_848X480, Intrinsics, nominal_d435

unit = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1)


@settings(max_examples=50, deadline=None)
@given(axis=unit, ref=unit)
def test_hole_frame_is_right_handed_with_x_from_the_reference(axis, ref):
    a, r = np.array(axis), np.array(ref)
    z = a / np.linalg.norm(a)
    in_plane = r / np.linalg.norm(r) - (r / np.linalg.norm(r) @ z) * z
    length = np.linalg.norm(in_plane)
    if abs(length - MIN_REFERENCE_IN_PLANE) < 1e-9:
        return  # on the limit itself either answer is right
    if length < MIN_REFERENCE_IN_PLANE:
        with pytest.raises(ReferenceParallelError):
            hole_frame(np.zeros(3), a, r)
        return
    t = hole_frame(np.array([1.0, 2.0, 3.0]), a, r)
    rot = t[:3, :3]
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    assert angle_between_deg(rot[:, 2], z) < 1e-9
    assert angle_between_deg(rot[:, 0], in_plane) < 1e-6
    np.testing.assert_allclose(t[:3, 3], [1.0, 2.0, 3.0])


def test_intrinsics_from_mapping_and_its_errors():
    data = {"width": 848, "height": 480, "fx": 425, "fy": 425.5, "ppx": 423, "ppy": 240}
    assert Intrinsics.from_mapping(data).to_dict() == {**data, "fx": 425.0, "ppx": 423.0}
    for bad, msg in (
        ({k: v for k, v in data.items() if k != "fx"}, "missing fx"),
        ({**data, "skew": 0}, "unknown"),
        ({**data, "width": 848.5}, "integers"),
        ({**data, "fx": -1}, "> 0"),
        ({**data, "ppx": float("nan")}, "finite"),
        ({**data, "fy": "a"}, "numbers"),
        ([1, 2], "expected an object"),
    ):
        with pytest.raises(ValueError, match=msg):
            Intrinsics.from_mapping(bad)


def test_rays_and_projection_agree():
    intr = D435_848X480
    xn, yn = intr.ray_coordinates(np.float64)
    p = np.array([[xn[100] * 2.0, yn[50] * 2.0, 2.0]])
    np.testing.assert_allclose(intr.project(p), [[100.0, 50.0]], atol=1e-9)
    assert nominal_d435(640, 480).fx == 384.0 and D435_848X480.fx == 425.0
