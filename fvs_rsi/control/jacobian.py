"""The feature Jacobian J = ∂e/∂x and the Newton step Δx = J⁻¹·e (the paper's eq. 1).

The parameters x = [x y z b c] (the paper's, no rotation a about the optical axis) are a small
rigid motion of the scene — hole, D, the points p1, p2 — relative to the camera, expressed in
the current camera frame:

    T_cam'_hole = [Rot(ω), t] · T_cam_hole,   t = (x, y, z) metres,   ω = (c, b, 0) radians,

ω a rotation vector: b about the camera's y axis, c about its x axis. A point moves as
p -> Rot(ω)·p + t, so

    ∂p/∂(x, y, z) = I,   ∂p/∂b = e_y × p = (p_z, 0, −p_x),   ∂p/∂c = e_x × p = (0, −p_z, p_y).

Sign: this is the paper's (its ∂p/∂x = +I and its b column). Moving the *camera* by Δ moves the
scene by −Δ relative to it (to first order), so e(Δ) ≈ e − J·Δ and the camera step that zeroes
the error to first order is Δx = +J⁻¹·e, exactly as the paper writes it. In the servo the step
is the camera motion T_cam_cam' = [Rot((Δc, Δb, 0)), (Δx, Δy, Δz)].

Erratum. The paper prints the last column of ∂p/∂x as (−p_y, p_x, 0). That is e_z × p, the
derivative for a rotation about the camera's z axis (the optical axis, which x excludes), not
about x. At the goal (p1 = 0, p2 = (0, 0, L)) that column is all zero in e's rows and the rows of
p1y and p2y coincide, so the printed J is singular exactly where the servo must converge. With
the column for x, (0, −p_z, p_y), det J = ±(p2z − p1z)² = ±(L·z_D,z)², which is L² at the goal
and vanishes only when D's axis is perpendicular to the optical axis. The tests check this J
against central finite differences of the features under the finite motion above.

Rows in e's order (p1x, p2x, p1y, p2y, p1z) and columns (x, y, z, b, c):

    [1 0 0  p1z    0  ]
    [1 0 0  p2z    0  ]
    [0 1 0   0   −p1z ]
    [0 1 0   0   −p2z ]
    [0 0 1 −p1x   p1y ]

The structure solves in closed form (two 2x2 pairs, then z): a handful of float operations,
some 25-30 times faster than numpy.linalg.solve on the 5x5 (benchmarks/bench_servo.py), and
identical to it to rounding (tested).
"""

from __future__ import annotations

import numpy as np

from fvs_rsi.control.features import Error5, Vec3

Step5 = tuple[float, float, float, float, float]


def jacobian(p1: Vec3, p2: Vec3) -> np.ndarray:
    """J = ∂e/∂[x y z b c] at the points p1, p2 (metres; b, c columns per radian)."""
    p1x, p1y, p1z = p1
    p2z = p2[2]
    return np.array(
        [
            [1.0, 0.0, 0.0, p1z, 0.0],
            [1.0, 0.0, 0.0, p2z, 0.0],
            [0.0, 1.0, 0.0, 0.0, -p1z],
            [0.0, 1.0, 0.0, 0.0, -p2z],
            [0.0, 0.0, 1.0, -p1x, p1y],
        ]
    )


def newton_step(p1: Vec3, p2: Vec3, e: Error5) -> Step5:
    """Δx = J⁻¹·e = (Δx, Δy, Δz in metres, Δb, Δc in radians), the camera motion that zeroes e
    to first order. Needs p2z ≠ p1z (D's axis not perpendicular to the optical axis; the servo
    checks that first)."""
    e1, e2, e3, e4, e5 = e
    p1x, p1y, p1z = p1
    inv_d = 1.0 / (p2[2] - p1z)
    # Rows p1x, p2x: x + p_z·b = e  ->  b from their difference, then x.
    b = (e2 - e1) * inv_d
    x = e1 - p1z * b
    # Rows p1y, p2y: y − p_z·c = e  ->  c, then y.
    c = (e3 - e4) * inv_d
    y = e3 + p1z * c
    # Row p1z: z − p1x·b + p1y·c = e5.
    z = e5 + p1x * b - p1y * c
    return (x, y, z, b, c)
