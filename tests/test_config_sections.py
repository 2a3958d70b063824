"""Settings.from_sections: a Settings for an embedding program, from no environment or file."""

from __future__ import annotations

import pytest

from fvs_rsi.config import ControlConfig, SafetyConfig, Settings


def test_sections_given_win_and_the_environment_is_not_read(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("FVS_CONTROL__V_MAX", "0.001")
    monkeypatch.setenv("FVS_RSI__PORT", "50000")
    s = Settings.from_sections(control=ControlConfig(beta_p=0.2))
    assert s.control.beta_p == 0.2 and s.control.v_max == 0.05
    assert s.rsi.port == 49152 and s.safety == SafetyConfig()
    assert Settings().control.v_max == 0.001  # the environment is read by Settings() itself


def test_a_name_that_is_no_section_or_a_wrong_type_is_refused() -> None:
    with pytest.raises(TypeError, match="no section bogus"):
        Settings.from_sections(bogus=ControlConfig())
    with pytest.raises(TypeError, match="no section safety=ControlConfig"):
        Settings.from_sections(safety=ControlConfig())


def test_a_pose_section_is_its_transform() -> None:
    import numpy as np

    from fvs_rsi.config import PoseConfig
    from fvs_rsi.pose import pose_to_matrix

    p = PoseConfig(x=0.1, y=-0.2, z=0.3, a=10.0, b=-20.0, c=30.0)
    assert np.array_equal(p.matrix(), pose_to_matrix(0.1, -0.2, 0.3, 10.0, -20.0, 30.0))
    assert np.array_equal(PoseConfig().matrix(), np.eye(4))
