"""``[camera.mount]`` tables as matrices and back, and written out as a ready TOML table."""

from __future__ import annotations

import numpy as np

from fvs_rsi.config import PoseConfig
from fvs_rsi.pose import matrix_to_pose


def matrix_pose_config(t: np.ndarray) -> PoseConfig:
    x, y, z, a, b, c = matrix_to_pose(t)
    return PoseConfig(x=x, y=y, z=z, a=a, b=b, c=c)


def mount_toml(mount: PoseConfig, comment: str) -> str:
    """A ``[camera.mount]`` table to paste into the config (or include as it is)."""
    values = ", ".join(f"{k} = {getattr(mount, k):.6f}" for k in "xyzabc")
    return f"# {comment}\n[camera]\nmount = {{ {values} }}\n"
