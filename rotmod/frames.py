"""Frames and rotations on :class:`scipy.spatial.transform.Rotation`.

Holds: attitude from/to Euler angles in the NED/FRD convention (docs/design.md, Conventions), the
rotation about the sensor z (modulation) axis, mount frames (the frame fixed to
the vehicle whose z axis is the rotation axis), the skew matrix, and an exact
cumulative product of many rotations (a parallel prefix scan, vectorised).

Conventions: ``C_ab`` maps coordinates in frame b to frame a (``v_a = C_ab v_b``).
A :class:`Rotation` ``R`` stands for ``C_ab`` with ``R.apply(v_b) == v_a``.
Frames: n = NED navigation, b = FRD vehicle body, m = mount (z = rotation axis,
x at the index angle zero), s = sensor.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation


def attitude_from_euler(roll: ArrayLike, pitch: ArrayLike, yaw: ArrayLike) -> Rotation:
    """``C_nb`` from roll, pitch, yaw (rad), aerospace z-y-x order (FRD body in NED)."""
    angles = np.stack(np.broadcast_arrays(np.asarray(yaw, float), np.asarray(pitch, float),
                                          np.asarray(roll, float)), axis=-1)
    return Rotation.from_euler("ZYX", angles)


def euler_from_attitude(c_nb: Rotation) -> NDArray:
    """Roll, pitch, yaw (rad) of ``C_nb``, shape ``(..., 3)``; yaw in (-pi, pi]."""
    ypr = c_nb.as_euler("ZYX")
    return ypr[..., ::-1].copy()


def rotation_z(angle: ArrayLike) -> Rotation:
    """Rotation by ``angle`` (rad) about the z axis (the modulation rotation ``C_ms``)."""
    a = np.asarray(angle, dtype=float)
    rv = np.zeros(a.shape + (3,))
    rv[..., 2] = a
    return Rotation.from_rotvec(rv)


def mount_frame(axis_b: ArrayLike, x_b: ArrayLike) -> Rotation:
    """``C_bm`` of a mount whose z axis is ``axis_b`` and x axis ``x_b`` (body coordinates)."""
    z = np.asarray(axis_b, dtype=float)
    x = np.asarray(x_b, dtype=float)
    z = z / np.linalg.norm(z)
    x = x - z * (x @ z)
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    return Rotation.from_matrix(np.column_stack([x, y, z]))


def skew(v: ArrayLike) -> NDArray:
    """Skew-symmetric (cross-product) matrix of ``v``, shape ``(..., 3, 3)``."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def quat_multiply(p: NDArray, q: NDArray) -> NDArray:
    """Hamilton product of quaternion arrays in scipy's scalar-last order, ``(..., 4)``.

    Equal to ``(Rotation.from_quat(p) * Rotation.from_quat(q)).as_quat()`` up to
    sign and normalisation; kept because scipy's product carries a per-call cost
    that dominates the prefix scans below.
    """
    px, py, pz, pw = np.moveaxis(p, -1, 0)
    qx, qy, qz, qw = np.moveaxis(q, -1, 0)
    return np.stack([
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
        pw * qw - px * qx - py * qy - pz * qz,
    ], axis=-1)


def cross3(a: NDArray, b: NDArray) -> NDArray:
    """Cross product of two 3-vectors; ``np.cross`` costs ~40 us a call on short vectors."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def rotvec_matrix(v: NDArray) -> NDArray:
    """Rotation matrix of the rotation vector ``v`` (Rodrigues), for one vector in a hot loop.

    Equal to ``Rotation.from_rotvec(v).as_matrix()`` (the tests hold them equal); a
    scipy object per step costs more than the SINS step's arithmetic.
    """
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    th2 = x * x + y * y + z * z
    if th2 < 1e-12:  # series to third order: exact to rounding for such angles
        a, b = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    return np.array([
        [1.0 - b * (y * y + z * z), b * x * y - a * z, b * x * z + a * y],
        [b * x * y + a * z, 1.0 - b * (x * x + z * z), b * y * z - a * x],
        [b * x * z - a * y, b * y * z + a * x, 1.0 - b * (x * x + y * y)],
    ])


def matrix_quat(c: NDArray) -> NDArray:
    """The unit quaternion (scipy's scalar-last order, ``w >= 0``) of one rotation matrix, for a hot loop.

    Shepperd's method (the largest of the four diagonal combinations taken as the pivot).
    Equal to ``Rotation.from_matrix(c).as_quat(canonical=True)`` for an orthonormal ``c``
    (the tests hold them equal); ``from_matrix`` costs four times ``from_quat`` a call.
    """
    m00, m01, m02 = float(c[0, 0]), float(c[0, 1]), float(c[0, 2])
    m10, m11, m12 = float(c[1, 0]), float(c[1, 1]), float(c[1, 2])
    m20, m21, m22 = float(c[2, 0]), float(c[2, 1]), float(c[2, 2])
    tr = m00 + m11 + m22
    k = max(range(4), key=(tr, m00, m11, m22).__getitem__)
    if k == 0:
        r = math.sqrt(1.0 + tr) * 2.0
        q = ((m21 - m12) / r, (m02 - m20) / r, (m10 - m01) / r, 0.25 * r)
    elif k == 1:
        r = math.sqrt(1.0 + m00 - m11 - m22) * 2.0
        q = (0.25 * r, (m01 + m10) / r, (m02 + m20) / r, (m21 - m12) / r)
    elif k == 2:
        r = math.sqrt(1.0 - m00 + m11 - m22) * 2.0
        q = ((m01 + m10) / r, 0.25 * r, (m12 + m21) / r, (m02 - m20) / r)
    else:
        r = math.sqrt(1.0 - m00 - m11 + m22) * 2.0
        q = ((m02 + m20) / r, (m12 + m21) / r, 0.25 * r, (m10 - m01) / r)
    out = np.array(q)
    out /= math.sqrt(float(out @ out))
    return -out if out[3] < 0.0 else out


def cumulative_product(rotations: Rotation) -> Rotation:
    """Inclusive running product ``P_k = R_0 R_1 ... R_k`` of a stack of rotations.

    A Hillis-Steele prefix scan: ``log2(n)`` vectorised passes instead of ``n``
    sequential products, with rounding that grows like ``log n`` rather than ``n``.
    """
    q = rotations.as_quat()
    if q.ndim == 1:
        return rotations
    q = q.copy()
    n = len(q)
    k = 1
    while k < n:
        q[k:] = quat_multiply(q[:-k], q[k:])  # right side is evaluated before assignment
        k *= 2
    return Rotation.from_quat(q)
