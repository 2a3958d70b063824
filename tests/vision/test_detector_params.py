import pytest
from pydantic import ValidationError

from fvs_rsi.config import VisionConfig
from fvs_rsi.vision.detector import DetectorParams
from fvs_rsi.vision.worker import detector_params


def test_vision_keys_reach_the_detector():
    params = detector_params(VisionConfig(expected_radius_m=0.03, radius_tolerance=0.2))
    assert params.expected_radius_m == 0.03 and params.radius_tolerance == 0.2
    assert params.min_radius_m == pytest.approx(0.024) and params.max_radius_m == pytest.approx(
        0.036
    )
    assert detector_params(VisionConfig()) == DetectorParams()  # defaults 0.02 and 0.3


@pytest.mark.parametrize(
    "bad", [{"expected_radius_m": 0.0}, {"expected_radius_m": 0.6}, {"radius_tolerance": 1.0},
            {"radius_tolerance": 0.0}, {"expected_radius_m": float("nan")}]
)  # fmt: skip
def test_bad_vision_keys_are_refused(bad):
    with pytest.raises(ValidationError):
        VisionConfig(**bad)
    if bad.get("expected_radius_m") != 0.6:  # 0.5 m is the config's bound, not the detector's
        with pytest.raises(ValueError):
            DetectorParams(**bad)
