"""3x3 rotations and 3-vectors on plain floats: the arithmetic of the 4 ms cycle.

numpy costs 1–5 µs per call on a 3- or 4-element array (allocation, dispatch); the same
arithmetic written out on Python floats costs a tenth of that, and the service does a few
dozen such operations per packet. So the per-cycle path works on tuples:

- ``Vec3``: (x, y, z);
- ``Rot``: a rotation matrix as 9 floats, row-major (r00 r01 r02 r10 ... r22).

fvs_rsi.pose (the 4x4 numpy API used everywhere off the hot path) is built on these same
functions, so both give the same floats. Conventions as in pose.py: KUKA A B C in degrees,
R = Rz(A)·Ry(B)·Rx(C); rotation vectors in radians.
"""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Rot = tuple[float, float, float, float, float, float, float, float, float]

# math.radians and math.degrees multiply by exactly these (CPython's mathmodule.c): the same
# floats without two calls per angle.
_RAD_PER_DEG = math.pi / 180.0
_DEG_PER_RAD = 180.0 / math.pi

IDENTITY: Rot = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)

# Below this |cos B| the Z-Y-X decomposition is at gimbal lock (B = ±90°): A and C are no longer
# separable, so A takes the whole rotation about the common axis and C is (about) 0. That reading
# moves the matrix by about |cos B|, so the threshold sits at rounding level (cos 90° in floats is
# 6e-17); above it C is computed from the matrix with A's rotation taken out, which keeps the
# round trip of the *matrix* exact however close B is to ±90°.
_GIMBAL_EPS = 1e-15


def from_abc_deg(a_deg: float, b_deg: float, c_deg: float) -> Rot:
    """R = Rz(A)·Ry(B)·Rx(C), written out."""
    a, b, c = a_deg * _RAD_PER_DEG, b_deg * _RAD_PER_DEG, c_deg * _RAD_PER_DEG
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    cc, sc = math.cos(c), math.sin(c)
    return (
        ca * cb,
        ca * sb * sc - sa * cc,
        ca * sb * cc + sa * sc,
        sa * cb,
        sa * sb * sc + ca * cc,
        sa * sb * cc - ca * sc,
        -sb,
        cb * sc,
        cb * cc,
    )


def to_abc_deg(r: Rot) -> Vec3:
    """KUKA A, B, C in degrees (A, C in [-180, 180], B in [-90, 90]) of a rotation."""
    r00, r01, r02, r10, r11, r12, r20, _, _ = r
    # cos B from the first column's XY part keeps full precision near B = ±90°, where asin(-r20)
    # would lose half the digits.
    cb = math.hypot(r00, r10)
    b = math.atan2(-r20, cb)
    # At gimbal lock (sin B = ±1) R = Rz(A ∓ C)·Ry(±90°) only through A ∓ C: A takes it all.
    a = math.atan2(r10, r00) if cb > _GIMBAL_EPS else math.atan2(-r01, r11)
    # C from Rz(A)ᵀ·R = Ry(B)·Rx(C), whose row 1 is (0, cos C, −sin C). Near gimbal lock A rests
    # on the tiny, rounding-dominated first column; taking C from the de-rotated matrix makes C
    # compensate whatever A came out as, so Rz(A)·Ry(B)·Rx(C) reproduces R to rounding. (Reading
    # C off r21, r22 = cos B·(sin C, cos C) instead loses all digits there: 1e-8 errors at 90°.)
    sa, ca = math.sin(a), math.cos(a)
    c = math.atan2(sa * r02 - ca * r12, ca * r11 - sa * r01)
    return a * _DEG_PER_RAD, b * _DEG_PER_RAD, c * _DEG_PER_RAD


def from_rotvec(wx: float, wy: float, wz: float) -> Rot:
    """Rodrigues: rotation by |w| radians about w/|w| (exact for any size, identity at 0).

    R = cos θ·I + sin θ·[k]× + (1 − cos θ)·k·kᵀ, with 1 − cos θ as 2·sin²(θ/2) so small angles
    keep their digits."""
    theta = math.hypot(wx, wy, wz)
    if theta == 0.0:
        return IDENTITY
    kx, ky, kz = wx / theta, wy / theta, wz / theta
    s, c = math.sin(theta), math.cos(theta)
    v = 2.0 * math.sin(0.5 * theta) ** 2
    return (
        c + v * kx * kx,
        v * kx * ky - s * kz,
        v * kx * kz + s * ky,
        v * kx * ky + s * kz,
        c + v * ky * ky,
        v * ky * kz - s * kx,
        v * kx * kz - s * ky,
        v * ky * kz + s * kx,
        c + v * kz * kz,
    )


def angle_deg(r: Rot) -> float:
    """The rotation's angle (0..180°): atan2 of sin θ (from the skew part) and cos θ (from the
    trace), accurate at every angle (acos of the trace alone loses half the digits near 0 and
    180°). NaN when the matrix is not finite."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    vx, vy, vz = r21 - r12, r02 - r20, r10 - r01
    sin_theta = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    cos_theta = 0.5 * (r00 + r11 + r22 - 1.0)
    if not math.isfinite(sin_theta + cos_theta):
        return math.nan
    return math.atan2(sin_theta, cos_theta) * _DEG_PER_RAD


def mul(a: Rot, b: Rot) -> Rot:
    """a·b."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = b
    return (
        a00 * b00 + a01 * b10 + a02 * b20,
        a00 * b01 + a01 * b11 + a02 * b21,
        a00 * b02 + a01 * b12 + a02 * b22,
        a10 * b00 + a11 * b10 + a12 * b20,
        a10 * b01 + a11 * b11 + a12 * b21,
        a10 * b02 + a11 * b12 + a12 * b22,
        a20 * b00 + a21 * b10 + a22 * b20,
        a20 * b01 + a21 * b11 + a22 * b21,
        a20 * b02 + a21 * b12 + a22 * b22,
    )


def transpose(a: Rot) -> Rot:
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    return (a00, a10, a20, a01, a11, a21, a02, a12, a22)


def relative_angle_deg(a: Rot, b: Rot) -> float:
    """The angle of aᵀ·b: how far b is turned from a (the same seen from any frame).

    ``angle_deg(mul(transpose(a), b))`` written out: the same products summed in the same order
    (so the same float, tested), without building the transpose and the product."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = b
    # (aᵀ·b)_ij = a_0i·b_0j + a_1i·b_1j + a_2i·b_2j
    vx = (a02 * b01 + a12 * b11 + a22 * b21) - (a01 * b02 + a11 * b12 + a21 * b22)
    vy = (a00 * b02 + a10 * b12 + a20 * b22) - (a02 * b00 + a12 * b10 + a22 * b20)
    vz = (a01 * b00 + a11 * b10 + a21 * b20) - (a00 * b01 + a10 * b11 + a20 * b21)
    sin_theta = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    trace = (
        (a00 * b00 + a10 * b10 + a20 * b20)
        + (a01 * b01 + a11 * b11 + a21 * b21)
        + (a02 * b02 + a12 * b12 + a22 * b22)
    )
    cos_theta = 0.5 * (trace - 1.0)
    if not math.isfinite(sin_theta + cos_theta):
        return math.nan
    return math.atan2(sin_theta, cos_theta) * _DEG_PER_RAD


def rotate(r: Rot, v: Vec3) -> Vec3:
    """r·v. (One unpacking, not nine subscripts: ten times a packet.)"""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    x, y, z = v
    return (
        r00 * x + r01 * y + r02 * z,
        r10 * x + r11 * y + r12 * z,
        r20 * x + r21 * y + r22 * z,
    )


def of_rows(rows: list[list[float]]) -> Pose:
    """The rotation and translation of a rigid transform given as rows (``T.tolist()`` of a
    4x4 or 3x4); the rotation alone of a 3x3 (translation zero then)."""
    r0, r1, r2 = rows[0], rows[1], rows[2]
    rot: Rot = (r0[0], r0[1], r0[2], r1[0], r1[1], r1[2], r2[0], r2[1], r2[2])
    if len(r0) < 4:
        return rot, (0.0, 0.0, 0.0)
    return rot, (r0[3], r1[3], r2[3])


def transform_rows(rot: Rot, p: Vec3) -> list[list[float]]:
    """The 4x4 homogeneous transform [rot, p] as rows (for ``np.array``)."""
    return [
        [rot[0], rot[1], rot[2], p[0]],
        [rot[3], rot[4], rot[5], p[1]],
        [rot[6], rot[7], rot[8], p[2]],
        [0.0, 0.0, 0.0, 1.0],
    ]


Pose = tuple[Rot, Vec3]  # a rigid transform [rot, p] as floats


def compose(a: Pose, b: Pose) -> Pose:
    """a·b of two rigid transforms."""
    ra, pa = a
    rb, pb = b
    qx, qy, qz = rotate(ra, pb)
    return mul(ra, rb), (qx + pa[0], qy + pa[1], qz + pa[2])


def relative(a: Pose, b: Pose) -> Pose:
    """a⁻¹·b of two rigid transforms (transpose, no general inverse)."""
    ra, pa = a
    rb, pb = b
    ra_t = transpose(ra)
    return mul(ra_t, rb), rotate(ra_t, (pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]))
